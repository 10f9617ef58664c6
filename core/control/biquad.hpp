#pragma once
// Second-order digital filter sections of the run-time controllers (the PID's output notch and low-pass,
// the TPF's sensor notch), designed by the bilinear transform prewarped to their centre frequency w0,
// k = tan(pi f0 Ts):
//
//   notch       H(s) = (s^2 + w0^2) / (s^2 + s w0 / Q + w0^2)
//   low-pass    H(s) = w0^2 / (s^2 + s w0 / Q + w0^2),   Q = 1/sqrt(2) (Butterworth)
//
// and run in transposed direct form II with a0 = 1, per sample:
//
//   y = b0 v + z1,   z1 <- b1 v - a1 y + z2,   z2 <- b2 v - a2 y.
//
// As a state-space system over (z1, z2): A = [-a1 1; -a2 0], B = [b1 - a1 b0; b2 - a2 b0], C = [1 0], D = b0.
// advance() is real-time safe (no allocation, no exception).
namespace amb::control {

struct Biquad {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;  ///< the identity by default
  bool is_identity() const { return b0 == 1.0 && b1 == 0.0 && b2 == 0.0 && a1 == 0.0 && a2 == 0.0; }
};

struct BiquadState {
  double z1 = 0.0, z2 = 0.0;
};

/// Notch at centre_hz with quality Q = centre / -3 dB bandwidth. Preconditions (the callers validate their
/// configuration): 0 < centre_hz < Nyquist, quality > 0, sample_time_s > 0.
Biquad notch_biquad(double centre_hz, double quality, double sample_time_s);

/// Butterworth low-pass with its -3 dB corner at corner_hz (0 < corner_hz < Nyquist).
Biquad butterworth_lowpass_biquad(double corner_hz, double sample_time_s);

/// One sample through the section: returns y and updates the state.
inline double advance(const Biquad& f, BiquadState& z, double v) noexcept {
  const double y = f.b0 * v + z.z1;
  z.z1 = f.b1 * v - f.a1 * y + z.z2;
  z.z2 = f.b2 * v - f.a2 * y;
  return y;
}

}  // namespace amb::control
