#include "core/rotor/electronics.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace amb::rotor {
namespace {

using numerics::StateSpace;

StateSpace gain(double k) {
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(0, 0);
  s.B = Eigen::MatrixXd::Zero(0, 1);
  s.C = Eigen::MatrixXd::Zero(1, 0);
  s.D = Eigen::MatrixXd::Constant(1, 1, k);
  return s;
}

/// k * (s^2 + c1 s + c0) / (s^2 + a s + w^2) in the scaled form x1' = w x2, x2' = -w x1 - a x2 + w u,
/// whose transfer functions are X1/U = w^2 / den and X2/U = w s / den.
StateSpace biquad(double w, double a, double c1, double c0, double k) {
  StateSpace s;
  s.A.resize(2, 2);
  s.A << 0.0, w, -w, -a;
  s.B.resize(2, 1);
  s.B << 0.0, w;
  // k (s^2 + c1 s + c0) / den = k + k ((c1 - a) s + (c0 - w^2)) / den
  s.C.resize(1, 2);
  s.C << k * (c0 - w * w) / (w * w), k * (c1 - a) / w;
  s.D = Eigen::MatrixXd::Constant(1, 1, k);
  return s;
}

/// p / (s + p)
StateSpace first_order(double p) {
  StateSpace s;
  s.A = Eigen::MatrixXd::Constant(1, 1, -p);
  s.B = Eigen::MatrixXd::Constant(1, 1, p);
  s.C = Eigen::MatrixXd::Constant(1, 1, 1.0);
  s.D = Eigen::MatrixXd::Zero(1, 1);
  return s;
}

double factorial(int n) {
  double f = 1.0;
  for (int i = 2; i <= n; ++i) f *= i;
  return f;
}

}  // namespace

StateSpace amplifier_model(const AmplifierParams& p) {
  const double w = p.natural_frequency_rad_s;
  StateSpace s = numerics::series(first_order(p.pole1_rad_s), first_order(p.pole2_rad_s));
  // w^2 / (s^2 + 2 xi w s + w^2) is the biquad with c1 = 0, c0 = 0 seen through x1 only.
  StateSpace second = biquad(w, 2 * p.damping_ratio * w, 0.0, 0.0, 0.0);
  second.C << 1.0, 0.0;
  second.D.setZero();
  s = numerics::series(s, second);
  s = numerics::series(s, gain(p.dc_gain_A_V));
  return s;
}

StateSpace chebyshev2_lowpass(int n, double As_dB, double ws) {
  if (n <= 0 || n % 2 != 0)
    throw std::invalid_argument("chebyshev2_lowpass: order must be even and positive");
  const double pi = std::numbers::pi;
  const double eps = 1.0 / std::sqrt(std::pow(10.0, As_dB / 10.0) - 1.0);
  const double mu = std::asinh(1.0 / eps) / n;
  StateSpace s = gain(1.0);
  for (int k = 1; k <= n / 2; ++k) {
    const double theta = (2.0 * k - 1.0) * pi / (2.0 * n);
    const std::complex<double> proto(-std::sinh(mu) * std::sin(theta), std::cosh(mu) * std::cos(theta));
    const std::complex<double> pole = ws / proto;
    const double wz = ws / std::cos(theta);
    const double w = std::abs(pole);
    const double a = -2.0 * pole.real();
    s = numerics::series(s, biquad(w, a, 0.0, wz * wz, (w * w) / (wz * wz)));
  }
  return s;
}

StateSpace sensor_model(const SensorParams& p) {
  StateSpace s =
      numerics::series(gain(p.gain_V_m), chebyshev2_lowpass(p.aaf_order, p.aaf_stopband_attenuation_dB,
                                                            2 * std::numbers::pi * p.aaf_stopband_edge_hz));
  return s;
}

StateSpace sampling_filter_model(const SamplingFilterParams& p) {
  const double w = 2 * std::numbers::pi * p.cutoff_hz;
  StateSpace s = gain(1.0);
  for (int i = 0; i < p.count; ++i) {
    StateSpace sec = biquad(w, 2 * p.damping_ratio * w, 0.0, 0.0, 0.0);
    sec.C << 1.0, 0.0;
    s = numerics::series(s, sec);
  }
  return s;
}

StateSpace pade_delay(double tau, int N) {
  if (N <= 0 || !(tau > 0)) throw std::invalid_argument("pade_delay: order and delay must be positive");
  // Coefficients of P(x) = sum c_k x^k; H(p) = P(-p) / P(p) with p = s tau.
  Eigen::VectorXd c(N + 1);
  for (int k = 0; k <= N; ++k) {
    c[k] = factorial(2 * N - k) * factorial(N) / (factorial(2 * N) * factorial(k) * factorial(N - k));
  }
  const double d = (N % 2 == 0) ? 1.0 : -1.0;  // leading coefficients: (-1)^N c_N / c_N
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(N, N);
  for (int i = 0; i + 1 < N; ++i) s.A(i, i + 1) = 1.0;
  for (int k = 0; k < N; ++k) s.A(N - 1, k) = -c[k] / c[N];
  s.B = Eigen::MatrixXd::Zero(N, 1);
  s.B(N - 1, 0) = 1.0;
  s.C.resize(1, N);
  for (int k = 0; k < N; ++k) {
    const double num_k = ((k % 2 == 0) ? 1.0 : -1.0) * c[k];
    s.C(0, k) = (num_k - d * c[k]) / c[N];
  }
  s.D = Eigen::MatrixXd::Constant(1, 1, d);
  // Time scaling p = s tau: (A, B) -> (A / tau, B / tau).
  s.A /= tau;
  s.B /= tau;
  return s;
}

StateSpace filter_and_delay_model(const SamplingFilterParams& f, const DelayParams& d) {
  return numerics::series(sampling_filter_model(f), pade_delay(d.delay_s(), d.pade_order));
}

std::complex<double> frequency_response(const StateSpace& s, double w) {
  const int n = s.states();
  if (n == 0) return s.D(0, 0);
  const Eigen::MatrixXcd M =
      std::complex<double>(0.0, w) * Eigen::MatrixXcd::Identity(n, n) - s.A.cast<std::complex<double>>();
  const Eigen::VectorXcd x = M.partialPivLu().solve(s.B.col(0).cast<std::complex<double>>());
  return (s.C.row(0).cast<std::complex<double>>() * x)(0, 0) + s.D(0, 0);
}

Eigen::VectorXd unwrapped_phase(const StateSpace& s, const Eigen::VectorXd& w) {
  Eigen::VectorXd ph(w.size());
  double prev = std::arg(frequency_response(s, 0.0));
  double offset = 0.0;
  for (int i = 0; i < w.size(); ++i) {
    // Walk up from DC (or from the previous point) in small steps so that no jump is missed.
    const double w0 = (i == 0) ? 0.0 : w[i - 1];
    const int sub = 8;
    double a = 0.0;
    for (int j = 1; j <= sub; ++j) {
      a = std::arg(frequency_response(s, w0 + (w[i] - w0) * j / sub));
      double step = a - prev;
      if (step > std::numbers::pi) offset -= 2 * std::numbers::pi;
      if (step < -std::numbers::pi) offset += 2 * std::numbers::pi;
      prev = a;
    }
    ph[i] = a + offset;
  }
  return ph;
}

StateSpace replicate_diagonal(const StateSpace& siso, int channels) {
  const int n = siso.states();
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(n * channels, n * channels);
  s.B = Eigen::MatrixXd::Zero(n * channels, channels);
  s.C = Eigen::MatrixXd::Zero(channels, n * channels);
  s.D = Eigen::MatrixXd::Zero(channels, channels);
  for (int c = 0; c < channels; ++c) {
    s.A.block(c * n, c * n, n, n) = siso.A;
    s.B.block(c * n, c, n, 1) = siso.B;
    s.C.block(c, c * n, 1, n) = siso.C;
    s.D(c, c) = siso.D(0, 0);
  }
  return s;
}

double fit_equivalent_delay(const StateSpace& chain, double f_min, double f_max, int points) {
  Eigen::VectorXd w(points);
  for (int i = 0; i < points; ++i) {
    w[i] = 2 * std::numbers::pi * f_min * std::pow(f_max / f_min, static_cast<double>(i) / (points - 1));
  }
  const Eigen::VectorXd ph = unwrapped_phase(chain, w);
  return -w.dot(ph) / w.squaredNorm();
}

}  // namespace amb::rotor
