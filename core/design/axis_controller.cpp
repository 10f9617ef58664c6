#include "core/design/axis_controller.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/rotor/rotor_models.hpp"

namespace amb::control {
namespace {

using Complex = std::complex<double>;
using Eigen::MatrixXcd;

/// C (zI - A)^-1 B + D at one point z.
MatrixXcd response_at(const numerics::StateSpace& s, Complex z) {
  const int n = s.states();
  if (n == 0) return s.D.cast<Complex>();
  MatrixXcd zA = -s.A.cast<Complex>();
  zA.diagonal().array() += z;
  return s.C.cast<Complex>() * zA.partialPivLu().solve(s.B.cast<Complex>()) + s.D.cast<Complex>();
}

struct SensitivityAt {
  const numerics::StateSpace& plant;
  const numerics::StateSpace& controller;
  int delay;

  double operator()(double f_hz) const {
    const Complex z = std::exp(Complex(0.0, 2.0 * std::numbers::pi * f_hz * plant.Ts));
    const MatrixXcd L = response_at(plant, z) * std::pow(z, -delay) * response_at(controller, z);
    const int p = static_cast<int>(L.rows());
    const MatrixXcd S = (MatrixXcd::Identity(p, p) - L).inverse();
    return Eigen::JacobiSVD<MatrixXcd>(S).singularValues()(0);
  }
};

}  // namespace

numerics::StateSpace replicate_axes(const numerics::StateSpace& K) {
  K.validate();
  if (K.inputs() != 2 || K.outputs() != 2) {
    throw std::invalid_argument("replicate_axes: the axis controller is " + std::to_string(K.outputs()) +
                                "x" + std::to_string(K.inputs()) + ", expected 2x2 (NDE, DE)");
  }
  const int n = K.states();
  numerics::StateSpace R;
  R.Ts = K.Ts;
  R.A = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  R.B = Eigen::MatrixXd::Zero(2 * n, 4);
  R.C = Eigen::MatrixXd::Zero(4, 2 * n);
  R.D = Eigen::MatrixXd::Zero(4, 4);
  for (int a = 0; a < 2; ++a) {
    R.A.block(a * n, a * n, n, n) = K.A;
    for (int i = 0; i < 2; ++i) {
      const int ci = rotor::kAxisChannels[a][i];
      R.B.block(a * n, ci, n, 1) = K.B.col(i);
      R.C.block(ci, a * n, 1, n) = K.C.row(i);
      for (int j = 0; j < 2; ++j) R.D(ci, rotor::kAxisChannels[a][j]) = K.D(i, j);
    }
  }
  R.input_names.assign(rotor::kRotorChannels.begin(), rotor::kRotorChannels.end());
  R.output_names = R.input_names;
  for (const char* axis : {"x_", "y_"}) {
    for (int i = 0; i < n; ++i) {
      R.state_names.push_back(axis + (K.state_names.empty() ? std::to_string(i) : K.state_names[i]));
    }
  }
  return R;
}

ObserverFeedbackDesign replicate_axes(const ObserverFeedbackDesign& a) {
  const int n = static_cast<int>(a.Phi.rows()), m = static_cast<int>(a.Gamma.cols());
  const int p = static_cast<int>(a.C.rows()), L = a.loop_delay_steps, nq = static_cast<int>(a.Kq.cols());
  if (m != 2 || p != 2 || (nq != 0 && nq != 2) || a.Kb.cols() != L * m) {
    throw std::invalid_argument("replicate_axes: the axis design has " + std::to_string(m) + " inputs and " +
                                std::to_string(p) + " outputs, expected 2 and 2 (NDE, DE)");
  }
  ObserverFeedbackDesign r;
  r.Ts = a.Ts;
  r.loop_delay_steps = L;
  r.Phi = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  r.Gamma = Eigen::MatrixXd::Zero(2 * n, 4);
  r.C = Eigen::MatrixXd::Zero(4, 2 * n);
  r.M = Eigen::MatrixXd::Zero(2 * n, 4);
  r.Kx = Eigen::MatrixXd::Zero(4, 2 * n);
  r.Kb = Eigen::MatrixXd::Zero(4, 4 * L);
  r.Kq = Eigen::MatrixXd::Zero(4, nq == 0 ? 0 : 4);
  for (int ax = 0; ax < 2; ++ax) {
    const int o = ax * n;
    const auto& ch = rotor::kAxisChannels[ax];
    r.Phi.block(o, o, n, n) = a.Phi;
    for (int i = 0; i < 2; ++i) {
      r.Gamma.block(o, ch[i], n, 1) = a.Gamma.col(i);
      r.C.block(ch[i], o, 1, n) = a.C.row(i);
      r.M.block(o, ch[i], n, 1) = a.M.col(i);
      r.Kx.block(ch[i], o, 1, n) = a.Kx.row(i);
      for (int j = 0; j < 2; ++j) {
        for (int k = 0; k < L; ++k) r.Kb(ch[i], 4 * k + ch[j]) = a.Kb(i, 2 * k + j);
        if (nq > 0) r.Kq(ch[i], ch[j]) = a.Kq(i, j);
      }
    }
  }
  return r;
}

LoopSensitivity sensitivity_peak_and_bandwidth(const numerics::StateSpace& plant,
                                               const numerics::StateSpace& controller, int loop_delay_steps,
                                               int grid_points, double f_min_hz) {
  constexpr const char* fn = "sensitivity_peak_and_bandwidth";
  plant.validate();
  controller.validate();
  if (!plant.is_discrete() || !controller.is_discrete() ||
      std::abs(plant.Ts - controller.Ts) > 1e-12 * plant.Ts) {
    throw std::invalid_argument(std::string(fn) + ": plant and controller must be discrete with the same Ts");
  }
  if (controller.inputs() != plant.outputs() || controller.outputs() != plant.inputs()) {
    throw std::invalid_argument(std::string(fn) + ": controller and plant sizes do not match");
  }
  if (grid_points < 16) throw std::invalid_argument(std::string(fn) + ": grid_points must be >= 16");
  const double nyquist_hz = 0.5 / plant.Ts;
  if (!(f_min_hz > 0.0) || !(f_min_hz < nyquist_hz)) {
    throw std::invalid_argument(std::string(fn) + ": f_min_hz = " + std::to_string(f_min_hz) +
                                ": must be in (0, Nyquist)");
  }
  const SensitivityAt sigma{plant, controller, loop_delay_steps};
  const double f_max_hz = 0.9999 * nyquist_hz;
  const double ratio = std::pow(f_max_hz / f_min_hz, 1.0 / (grid_points - 1));
  const double threshold = 1.0 / std::sqrt(2.0);
  LoopSensitivity r;
  int i_peak = 0, i_cross = -1;
  double f = f_min_hz;
  std::vector<double> grid(static_cast<std::size_t>(grid_points));
  for (int i = 0; i < grid_points; ++i, f *= ratio) {
    grid[static_cast<std::size_t>(i)] = f;
    const double s = sigma(f);
    if (s > r.peak) {
      r.peak = s;
      i_peak = i;
    }
    if (i_cross < 0 && s > threshold) i_cross = i;
  }
  if (i_cross < 0)
    throw std::runtime_error(std::string(fn) + ": sigma_max(S) stays below -3 dB up to Nyquist");
  // Bandwidth: bisection between the last grid point below and the first above the threshold.
  double lo = i_cross > 0 ? grid[static_cast<std::size_t>(i_cross - 1)] : 0.5 * f_min_hz,
         hi = grid[static_cast<std::size_t>(i_cross)];
  for (int k = 0; k < 40; ++k) {
    const double mid = 0.5 * (lo + hi);
    (sigma(mid) > threshold ? hi : lo) = mid;
  }
  r.bandwidth_hz = hi;
  // Peak: golden section between the grid neighbours of the maximum.
  double a = grid[static_cast<std::size_t>(std::max(i_peak - 1, 0))];
  double b = grid[static_cast<std::size_t>(std::min(i_peak + 1, grid_points - 1))];
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a), sc = sigma(c), sd = sigma(d);
  r.peak_frequency_hz = grid[static_cast<std::size_t>(i_peak)];
  for (int k = 0; k < 40; ++k) {
    if (sc > sd) {
      b = d, d = c, sd = sc, c = b - g * (b - a), sc = sigma(c);
    } else {
      a = c, c = d, sc = sd, d = a + g * (b - a), sd = sigma(d);
    }
  }
  const double s_refined = std::max(sc, sd);
  if (s_refined > r.peak) {
    r.peak = s_refined;
    r.peak_frequency_hz = sc > sd ? c : d;
  }
  return r;
}

}  // namespace amb::control
