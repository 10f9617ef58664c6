#include "core/design/delay_margin.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/design/closed_loop.hpp"
#include "core/link/link_config.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/frequency_response.hpp"

namespace amb::control {
namespace {

using cd = std::complex<double>;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

using numerics::DiscreteFrequencyResponse;

void check_loop(const numerics::StateSpace& P, const numerics::StateSpace& K, int L, const char* who) {
  P.validate();
  K.validate();
  if (!P.is_discrete() || !K.is_discrete())
    throw std::invalid_argument(std::string(who) + ": both systems must be discrete");
  if (std::abs(P.Ts - K.Ts) > 1e-12 * P.Ts)
    throw std::invalid_argument(std::string(who) + ": sample times differ");
  if (K.inputs() != P.outputs() || K.outputs() != P.inputs()) {
    throw std::invalid_argument(std::string(who) + ": controller is " + std::to_string(K.outputs()) + "x" +
                                std::to_string(K.inputs()) + ", plant is " + std::to_string(P.outputs()) +
                                "x" + std::to_string(P.inputs()));
  }
  if (P.D.size() > 0 && P.D.cwiseAbs().maxCoeff() > 0) {
    throw std::invalid_argument(std::string(who) + ": the plant must be strictly proper (D = 0)");
  }
  if (L < 0) throw std::invalid_argument(std::string(who) + ": negative loop delay");
}

void check_options(const SensitivityOptions& o) {
  if (o.grid_points < 2 || !(o.lowest_fraction_of_nyquist > 0.0 && o.lowest_fraction_of_nyquist < 1.0) ||
      o.refined_peaks < 0 || o.refine_iterations < 0) {
    throw std::invalid_argument("output_sensitivity_peak: bad SensitivityOptions");
  }
}

/// sigma_max((I - e^{-j w L Ts} P K)^-1) = 1 / sigma_min(I - e^{-j w L Ts} P K); +inf when singular.
double sensitivity_sigma(const Eigen::MatrixXcd& Pf, const Eigen::MatrixXcd& Kf, int L, double f, double ts) {
  const cd delay = std::polar(1.0, -kTwoPi * f * L * ts);
  const Eigen::MatrixXcd R = Eigen::MatrixXcd::Identity(Pf.rows(), Pf.rows()) - delay * (Pf * Kf);
  const double smin = Eigen::JacobiSVD<Eigen::MatrixXcd>(R).singularValues().minCoeff();
  return smin > 0.0 ? 1.0 / smin : std::numeric_limits<double>::infinity();
}

std::vector<double> base_grid(double nyquist_hz, const SensitivityOptions& o) {
  std::vector<double> f;
  f.reserve(static_cast<std::size_t>(o.grid_points) + 1);
  f.push_back(0.0);
  const double lo = std::log10(o.lowest_fraction_of_nyquist * nyquist_hz), hi = std::log10(nyquist_hz);
  for (int i = 0; i < o.grid_points; ++i) {
    f.push_back(std::pow(10.0, lo + (hi - lo) * i / (o.grid_points - 1)));
  }
  f.back() = nyquist_hz;
  return f;
}

// Evaluates sigma_max(S_o) on a frequency set and refines the largest local maxima.
class SensitivitySearch {
 public:
  SensitivitySearch(DiscreteFrequencyResponse& plant, DiscreteFrequencyResponse& controller, int L, double ts)
      : plant_(plant), controller_(controller), L_(L), ts_(ts) {}

  /// sigma at f (0 where f is a pole of P or K: the loop gain is infinite and S_o vanishes).
  double at(double f, const Eigen::MatrixXcd* plant_response = nullptr) {
    if (plant_response == nullptr) {
      if (!plant_.evaluate(f, pf_)) return 0.0;
      plant_response = &pf_;
    }
    if (!controller_.evaluate(f, kf_)) return 0.0;
    return sensitivity_sigma(*plant_response, kf_, L_, f, ts_);
  }

  /// `samples` (f, sigma) in any order; returns the refined peak.
  SensitivityPeak peak(std::vector<std::pair<double, double>> samples, const SensitivityOptions& o,
                       double nyquist) {
    std::sort(samples.begin(), samples.end());
    SensitivityPeak best;
    best.peak = -1.0;
    for (const auto& [f, s] : samples) {
      if (s > best.peak) best = {s, f};
    }
    // Local maxima, largest first.
    std::vector<std::size_t> maxima;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const double s = samples[i].second;
      const bool left = i == 0 || s >= samples[i - 1].second;
      const bool right = i + 1 == samples.size() || s >= samples[i + 1].second;
      if (left && right && std::isfinite(s)) maxima.push_back(i);
    }
    std::sort(maxima.begin(), maxima.end(),
              [&](std::size_t a, std::size_t b) { return samples[a].second > samples[b].second; });
    if (maxima.size() > static_cast<std::size_t>(o.refined_peaks))
      maxima.resize(static_cast<std::size_t>(o.refined_peaks));
    const double g = (std::sqrt(5.0) - 1.0) / 2.0;
    for (const std::size_t i : maxima) {
      double a = i == 0 ? samples[i].first : samples[i - 1].first;
      double b = i + 1 == samples.size() ? std::min(nyquist, samples[i].first) : samples[i + 1].first;
      double x1 = b - g * (b - a), x2 = a + g * (b - a);
      double s1 = at(x1), s2 = at(x2);
      for (int k = 0; k < o.refine_iterations; ++k) {
        if (s1 > s2) {
          b = x2;
          x2 = x1;
          s2 = s1;
          x1 = b - g * (b - a);
          s1 = at(x1);
        } else {
          a = x1;
          x1 = x2;
          s1 = s2;
          x2 = a + g * (b - a);
          s2 = at(x2);
        }
      }
      if (s1 > best.peak) best = {s1, x1};
      if (s2 > best.peak) best = {s2, x2};
    }
    return best;
  }

 private:
  DiscreteFrequencyResponse& plant_;
  DiscreteFrequencyResponse& controller_;
  int L_;
  double ts_;
  Eigen::MatrixXcd pf_, kf_;
};

/// Frequencies (0, Nyquist) of the eigenvalues of the closed loop near the unit circle, where narrow
/// sensitivity peaks sit.
std::vector<double> pole_frequencies(const Eigen::VectorXcd& ev, double ts) {
  std::vector<double> f;
  const double nyquist = 0.5 / ts;
  for (const cd& l : ev) {
    if (std::abs(l) < 0.5 || l.imag() <= 0.0) continue;
    const double fh = std::arg(l) / (kTwoPi * ts);
    if (fh > 0.0 && fh < nyquist) f.push_back(fh);
  }
  return f;
}

}  // namespace

double SensitivityPeak::peak_db() const { return 20.0 * std::log10(peak); }

Eigen::MatrixXcd output_sensitivity_matrix(const numerics::StateSpace& plant,
                                           const numerics::StateSpace& controller, int loop_delay_steps,
                                           double frequency_hz) {
  check_loop(plant, controller, loop_delay_steps, "output_sensitivity_matrix");
  DiscreteFrequencyResponse pr(plant), kr(controller);
  Eigen::MatrixXcd Pf, Kf;
  if (!pr.evaluate(frequency_hz, Pf) || !kr.evaluate(frequency_hz, Kf)) {
    throw std::runtime_error("output_sensitivity_matrix: f = " + std::to_string(frequency_hz) +
                             " Hz is a pole of the plant or the controller");
  }
  const cd delay = std::polar(1.0, -kTwoPi * frequency_hz * loop_delay_steps * plant.Ts);
  const Eigen::MatrixXcd R = Eigen::MatrixXcd::Identity(Pf.rows(), Pf.rows()) - delay * (Pf * Kf);
  return R.partialPivLu().inverse();
}

SensitivityPeak output_sensitivity_peak(const numerics::StateSpace& plant,
                                        const numerics::StateSpace& controller, int loop_delay_steps,
                                        const SensitivityOptions& options, std::span<const double> extra_hz) {
  check_loop(plant, controller, loop_delay_steps, "output_sensitivity_peak");
  check_options(options);
  const double nyquist = 0.5 / plant.Ts;
  DiscreteFrequencyResponse pr(plant), kr(controller);
  SensitivitySearch search(pr, kr, loop_delay_steps, plant.Ts);
  std::vector<std::pair<double, double>> samples;
  for (const double f : base_grid(nyquist, options)) samples.emplace_back(f, search.at(f));
  for (const double f : extra_hz) {
    if (f >= 0.0 && f <= nyquist) samples.emplace_back(f, search.at(f));
  }
  return search.peak(std::move(samples), options, nyquist);
}

LoopDelayMargin loop_delay_margin(const numerics::StateSpace& plant, const ControllerForDelay& controller,
                                  const LoopDelayOptions& options, const LoopDelayProgress& progress) {
  if (options.max_delay_steps < 1) {
    throw std::invalid_argument(
        "loop_delay_margin: max_delay_steps = " + std::to_string(options.max_delay_steps) + ": must be >= 1");
  }
  if (options.compute_sensitivity) check_options(options.sensitivity);
  const double ts = plant.Ts;
  const double nyquist = 0.5 / ts;
  DiscreteFrequencyResponse pr(plant);
  // The plant's response on the base grid is the same for every delay.
  std::vector<double> grid;
  std::vector<Eigen::MatrixXcd> plant_grid;
  std::vector<bool> plant_ok;
  LoopDelayMargin out;
  for (int d = 1; d <= options.max_delay_steps; ++d) {
    const numerics::StateSpace K = controller(d);
    check_loop(plant, K, d, "loop_delay_margin");
    LoopDelayPoint pt;
    pt.delay_steps = d;
    pt.controller_states = K.states();
    const Eigen::MatrixXd Acl = discrete_closed_loop(plant, K, d);
    const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(Acl, false).eigenvalues();
    pt.spectral_radius = ev.cwiseAbs().maxCoeff();
    pt.stable = pt.spectral_radius < 1.0;
    if (pt.stable && options.compute_sensitivity) {
      if (grid.empty()) {
        grid = base_grid(nyquist, options.sensitivity);
        plant_grid.resize(grid.size());
        plant_ok.resize(grid.size());
        for (std::size_t i = 0; i < grid.size(); ++i) plant_ok[i] = pr.evaluate(grid[i], plant_grid[i]);
      }
      DiscreteFrequencyResponse kr(K);
      SensitivitySearch search(pr, kr, d, ts);
      std::vector<std::pair<double, double>> samples;
      for (std::size_t i = 0; i < grid.size(); ++i) {
        samples.emplace_back(grid[i], plant_ok[i] ? search.at(grid[i], &plant_grid[i]) : 0.0);
      }
      for (const double f : pole_frequencies(ev, ts)) samples.emplace_back(f, search.at(f));
      pt.sensitivity = search.peak(std::move(samples), options.sensitivity, nyquist);
    }
    if (!pt.stable && out.first_unstable_steps == 0) out.first_unstable_steps = d;
    out.points.push_back(pt);
    if (progress) progress(pt);
    if (!pt.stable && options.stop_at_first_unstable) break;
  }
  out.margin_steps = out.first_unstable_steps == 0 ? options.max_delay_steps : out.first_unstable_steps - 1;
  return out;
}

double cable_delay_s_for_loop_delay(int loop_delay_steps, double sample_time_s) {
  if (loop_delay_steps < 1 || !(sample_time_s > 0.0)) {
    throw std::invalid_argument("cable_delay_s_for_loop_delay: need loop_delay_steps >= 1 and Ts > 0");
  }
  return 0.5 * (loop_delay_steps - 1) * sample_time_s;
}

double cable_length_km_for_delay(double delay_s, double velocity_factor) {
  if (!(velocity_factor > 0.0 && velocity_factor <= 1.0) || !(delay_s >= 0.0)) {
    throw std::invalid_argument("cable_length_km_for_delay: need velocity_factor in (0, 1] and delay >= 0");
  }
  return delay_s * velocity_factor * link::kSpeedOfLight_m_s / 1000.0;
}

double cable_length_km_for_loop_delay(int loop_delay_steps, double sample_time_s, double velocity_factor) {
  return cable_length_km_for_delay(cable_delay_s_for_loop_delay(loop_delay_steps, sample_time_s),
                                   velocity_factor);
}

numerics::DdeDelayScan scan_tpf_delays(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                       const Eigen::Ref<const Eigen::MatrixXd>& B,
                                       const Eigen::Ref<const Eigen::MatrixXd>& K,
                                       const std::vector<double>& delays_s,
                                       const numerics::DdeOptions& options,
                                       const numerics::DdeProgress& progress) {
  if (A.rows() != A.cols() || B.rows() != A.rows() || K.rows() != B.cols() || K.cols() != A.cols()) {
    throw std::invalid_argument("scan_tpf_delays: A is " + std::to_string(A.rows()) + "x" +
                                std::to_string(A.cols()) + ", B " + std::to_string(B.rows()) + "x" +
                                std::to_string(B.cols()) + ", K " + std::to_string(K.rows()) + "x" +
                                std::to_string(K.cols()) + ": need A n x n, B n x m, K m x n");
  }
  const Eigen::MatrixXd Am = A, BK = B * K;
  // (4.5): u(t) = K e^{AD} x(t), delayed by D in (4.1).
  const numerics::DelayedMatrix a1 = [Am, BK](double D) -> Eigen::MatrixXd {
    return BK * numerics::expm(Am * D);
  };
  return numerics::scan_dde_delays(A, a1, delays_s, options, progress);
}

}  // namespace amb::control
