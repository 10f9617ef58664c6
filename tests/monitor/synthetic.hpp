#pragma once
// Synthetic rotor signals with a known synchronous component, for the monitor's tests.
#include <Eigen/Core>
#include <cmath>
#include <random>

namespace amb::monitor::test {

inline constexpr double kPi = 3.14159265358979323846;

/// Keyphasor angle in [0, 2 pi) of a rotor accelerating uniformly from rpm0 to rpm1 over n samples.
inline Eigen::VectorXd keyphasor_angles(Eigen::Index n, double fs, double rpm0, double rpm1) {
  Eigen::VectorXd a(n);
  const double w0 = rpm0 * 2.0 * kPi / 60.0;
  const double w1 = rpm1 * 2.0 * kPi / 60.0;
  const double duration = static_cast<double>(n) / fs;
  const double alpha = (w1 - w0) / duration;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    a(i) = std::fmod(w0 * t + 0.5 * alpha * t * t + 0.3, 2.0 * kPi);
  }
  return a;
}

inline Eigen::VectorXd speeds(Eigen::Index n, double fs, double rpm0, double rpm1) {
  Eigen::VectorXd w(n);
  const double duration = static_cast<double>(n) / fs;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    w(i) = (rpm0 + (rpm1 - rpm0) * t / duration) * 2.0 * kPi / 60.0;
  }
  return w;
}

/// x = offset + amp cos(theta - phase) + harmonics (2X: 0.3 amp, 3X: 0.1 amp) + Gaussian noise.
inline Eigen::VectorXd synchronous_signal(const Eigen::VectorXd& theta, double amp, double phase,
                                          double offset, double noise_sigma, bool harmonics, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> noise(0.0, noise_sigma);
  Eigen::VectorXd x(theta.size());
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    const double th = theta(i);
    double v = offset + amp * std::cos(th - phase);
    if (harmonics) v += 0.3 * amp * std::cos(2.0 * th + 0.5) + 0.1 * amp * std::cos(3.0 * th - 1.0);
    x(i) = v + (noise_sigma > 0.0 ? noise(gen) : 0.0);
  }
  return x;
}

}  // namespace amb::monitor::test
