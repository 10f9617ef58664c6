#include "core/control/biquad.hpp"

#include <cmath>
#include <numbers>

namespace amb::control {

Biquad notch_biquad(double centre_hz, double quality, double sample_time_s) {
  const double k = std::tan(std::numbers::pi * centre_hz * sample_time_s);
  const double norm = 1.0 / (1.0 + k / quality + k * k);
  Biquad f;
  f.b0 = (1.0 + k * k) * norm;
  f.b1 = 2.0 * (k * k - 1.0) * norm;
  f.b2 = f.b0;
  f.a1 = f.b1;
  f.a2 = (1.0 - k / quality + k * k) * norm;
  return f;
}

Biquad butterworth_lowpass_biquad(double corner_hz, double sample_time_s) {
  const double k = std::tan(std::numbers::pi * corner_hz * sample_time_s);
  const double q = 1.0 / std::numbers::sqrt2;
  const double norm = 1.0 / (1.0 + k / q + k * k);
  Biquad f;
  f.b0 = k * k * norm;
  f.b1 = 2.0 * f.b0;
  f.b2 = f.b0;
  f.a1 = 2.0 * (k * k - 1.0) * norm;
  f.a2 = (1.0 - k / q + k * k) * norm;
  return f;
}

}  // namespace amb::control
