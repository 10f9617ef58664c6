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

// LAPACK ZGEES: complex Schur factorisation A = Q T Q^H (gfortran convention: trailing CHARACTER
// lengths).
extern "C" void zgees_(const char* jobvs, const char* sort, void* select, const int* n,
                       std::complex<double>* a, const int* lda, int* sdim, std::complex<double>* w,
                       std::complex<double>* vs, const int* ldvs, std::complex<double>* work,
                       const int* lwork, double* rwork, int* bwork, int* info, std::size_t, std::size_t);

// LAPACK DGEBAL with JOB = "S": a diagonal similarity D^-1 A D that equilibrates row and column norms.
extern "C" void dgebal_(const char* job, const int* n, double* a, const int* lda, int* ilo, int* ihi,
                        double* scale, int* info, std::size_t);

namespace amb::control {
namespace {

using cd = std::complex<double>;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// ---------------------------------------------------------------------------------------------------
// Frequency response of a discrete system at z = e^{j 2 pi f Ts}. The constructor scales A by a diagonal
// similarity (LAPACK DGEBAL) and reduces it to complex Schur form T = Q^H A Q (LAPACK ZGEES) once; every
// evaluation is then one triangular solve, O(n^2 m): G(z) = (C D Q) (z I - T)^-1 (Q^H D^-1 B) + D0.
//
// SLICOT TB05AD (Hessenberg form) was used first and was wrong by up to a factor of 40 on these loops:
// unbalanced on the full-predictor TPF (a delay line with large gains on it), balanced on the PID (four
// identical channels); an unscaled Schur form failed on the TPF too. tests/control/tpf_controller_test.cpp
// and tests/control/rotor_baselines_test.cpp check this one against a dense LU at every frequency they use.
class DiscreteFrequencyResponse {
 public:
  explicit DiscreteFrequencyResponse(const numerics::StateSpace& s)
      : d_(s.D.size() == 0 ? Eigen::MatrixXd::Zero(s.outputs(), s.inputs()) : s.D), ts_(s.Ts) {
    if (s.states() == 0) return;
    const int n = s.states();
    // Scale first: the controllers here mix metres, volts and large gains, and an unscaled Schur form of
    // such a far-from-normal matrix loses the resolvent (the full-predictor TPF at L = 17 by a factor 4).
    Eigen::MatrixXd a = s.A;
    Eigen::VectorXd scale(n);
    int ilo = 0, ihi = 0, info = 0;
    dgebal_("S", &n, a.data(), &n, &ilo, &ihi, scale.data(), &info, 1);
    if (info != 0)
      throw std::runtime_error("frequency response: DGEBAL failed, INFO = " + std::to_string(info));
    t_ = a.cast<cd>();
    Eigen::MatrixXcd q(n, n);
    Eigen::VectorXcd w(n);
    std::vector<double> rwork(static_cast<std::size_t>(n));
    int sdim = 0, lwork = -1;
    cd query;
    zgees_("V", "N", nullptr, &n, t_.data(), &n, &sdim, w.data(), q.data(), &n, &query, &lwork, rwork.data(),
           nullptr, &info, 1, 1);
    lwork = std::max(1, static_cast<int>(query.real()));
    std::vector<cd> work(static_cast<std::size_t>(lwork));
    zgees_("V", "N", nullptr, &n, t_.data(), &n, &sdim, w.data(), q.data(), &n, work.data(), &lwork,
           rwork.data(), nullptr, &info, 1, 1);
    if (info != 0)
      throw std::runtime_error("frequency response: ZGEES failed, INFO = " + std::to_string(info));
    qhb_ = q.adjoint() * (scale.cwiseInverse().asDiagonal() * s.B).cast<cd>();
    cq_ = (s.C * scale.asDiagonal()).cast<cd>() * q;
    work_.resize(qhb_.rows(), qhb_.cols());
    shifted_.resize(t_.rows(), t_.cols());
  }

  /// G(e^{j 2 pi f Ts}) into `out` (p x m). False where e^{j 2 pi f Ts} is numerically a pole.
  bool evaluate(double frequency_hz, Eigen::MatrixXcd& out) {
    const cd z = std::polar(1.0, kTwoPi * frequency_hz * ts_);
    out = d_.cast<cd>();
    if (t_.size() == 0) return true;
    shifted_ = -t_;
    shifted_.diagonal().array() += z;
    const double scale = std::max(1.0, shifted_.cwiseAbs().maxCoeff());
    if (shifted_.diagonal().cwiseAbs().minCoeff() <= 1e-13 * scale) return false;
    work_ = shifted_.triangularView<Eigen::Upper>().solve(qhb_);
    out.noalias() += cq_ * work_;
    return true;
  }

 private:
  Eigen::MatrixXd d_;
  double ts_;
  Eigen::MatrixXcd t_, qhb_, cq_, work_, shifted_;
};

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

Eigen::MatrixXcd output_sensitivity(const numerics::StateSpace& plant, const numerics::StateSpace& controller,
                                    int loop_delay_steps, double frequency_hz) {
  check_loop(plant, controller, loop_delay_steps, "output_sensitivity");
  DiscreteFrequencyResponse pr(plant), kr(controller);
  Eigen::MatrixXcd Pf, Kf;
  if (!pr.evaluate(frequency_hz, Pf) || !kr.evaluate(frequency_hz, Kf)) {
    throw std::runtime_error("output_sensitivity: f = " + std::to_string(frequency_hz) +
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

// ------------------------------------------------------------------------------------------------------
// Delay differential equations

namespace {

void check_dde(const Eigen::Ref<const Eigen::MatrixXd>& A0, const Eigen::Ref<const Eigen::MatrixXd>& A1,
               double tau, const char* who) {
  if (A0.rows() != A0.cols() || A1.rows() != A0.rows() || A1.cols() != A0.cols() || A0.rows() == 0) {
    throw std::invalid_argument(std::string(who) + ": A0 is " + std::to_string(A0.rows()) + "x" +
                                std::to_string(A0.cols()) + ", A1 is " + std::to_string(A1.rows()) + "x" +
                                std::to_string(A1.cols()) + ": both must be the same square size");
  }
  if (!A0.allFinite() || !A1.allFinite())
    throw std::invalid_argument(std::string(who) + ": non-finite entries");
  if (!(tau >= 0.0) || !std::isfinite(tau))
    throw std::invalid_argument(std::string(who) + ": delay must be >= 0");
}

void check_dde_options(const DdeOptions& o) {
  if (o.nodes < 2 || o.candidates < 1 || o.newton_iterations < 1 || !(o.newton_tolerance > 0.0) ||
      (o.check_nodes != 0 && o.check_nodes < 2)) {
    throw std::invalid_argument(
        "DdeOptions: nodes >= 2, candidates >= 1, newton_iterations >= 1, tolerance > 0");
  }
}

/// Chebyshev differentiation matrix on the extremal points x_j = cos(j pi / N), j = 0..N (the "cheb"
/// construction of L. N. Trefethen, Spectral Methods in MATLAB, SIAM 2000, ch. 6), with the diagonal
/// as minus the row sums (exact differentiation of constants).
Eigen::MatrixXd chebyshev_differentiation(int N) {
  Eigen::VectorXd x(N + 1), c(N + 1);
  for (int j = 0; j <= N; ++j) {
    x(j) = std::cos(std::numbers::pi * j / N);
    c(j) = ((j == 0 || j == N) ? 2.0 : 1.0) * ((j % 2 == 0) ? 1.0 : -1.0);
  }
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(N + 1, N + 1);
  for (int i = 0; i <= N; ++i) {
    for (int j = 0; j <= N; ++j) {
      if (i != j) D(i, j) = c(i) / c(j) / (x(i) - x(j));
    }
    D(i, i) = -D.row(i).sum();
  }
  return D;
}

std::vector<DdeRoot> distinct_rightmost(std::vector<DdeRoot> roots) {
  std::sort(roots.begin(), roots.end(),
            [](const DdeRoot& a, const DdeRoot& b) { return a.s.real() > b.s.real(); });
  std::vector<DdeRoot> out;
  for (const DdeRoot& r : roots) {
    const bool seen = std::any_of(out.begin(), out.end(), [&](const DdeRoot& q) {
      return std::abs(q.s - r.s) <= 1e-8 * (1.0 + std::abs(r.s));
    });
    if (!seen) out.push_back(r);
  }
  return out;
}

}  // namespace

DdeRoot refine_dde_root(const Eigen::Ref<const Eigen::MatrixXd>& A0,
                        const Eigen::Ref<const Eigen::MatrixXd>& A1, double tau, std::complex<double> s0,
                        const DdeOptions& o) {
  check_dde(A0, A1, tau, "refine_dde_root");
  const auto n = A0.rows();
  const Eigen::MatrixXcd A0c = A0.cast<cd>(), A1c = A1.cast<cd>();
  const Eigen::MatrixXcd I = Eigen::MatrixXcd::Identity(n, n);
  DdeRoot r;
  r.collocation = s0;
  cd s = s0;
  bool step_converged = false;
  for (int it = 0; it < o.newton_iterations; ++it) {
    const cd e = std::exp(-s * tau);
    const Eigen::MatrixXcd M = s * I - A0c - e * A1c;
    const Eigen::MatrixXcd dM = I + (tau * e) * A1c;
    // d/ds log det M(s) = tr(M^-1 M'(s)): the Newton step on det M without forming the determinant.
    // An exactly singular M (s is a root to working precision) gives a non-finite trace and ends the
    // iteration; the residual below decides.
    const cd t = M.partialPivLu().solve(dM).trace();
    if (!std::isfinite(t.real()) || !std::isfinite(t.imag()) || t == cd(0.0)) break;
    const cd ds = 1.0 / t;
    const cd next = s - ds;
    if (!std::isfinite(next.real()) || !std::isfinite(next.imag())) break;
    s = next;
    if (std::abs(ds) <= o.newton_tolerance * (1.0 + std::abs(s))) {
      step_converged = true;
      break;
    }
  }
  if (s.imag() < 0.0) s = std::conj(s);
  r.s = s;
  const cd e = std::exp(-s * tau);
  const Eigen::MatrixXcd M = s * I - A0c - e * A1c;
  const double smin = Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues().minCoeff();
  r.residual = smin / (std::abs(s) + A0.norm() + A1.norm() * std::abs(e));
  r.converged = std::isfinite(r.residual) && (r.residual < 1e-14 || (step_converged && r.residual < 1e-8));
  return r;
}

Eigen::VectorXcd dde_collocation_eigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& A0,
                                             const Eigen::Ref<const Eigen::MatrixXd>& A1, double tau, int N) {
  check_dde(A0, A1, tau, "dde_collocation_eigenvalues");
  if (N < 2) throw std::invalid_argument("dde_collocation_eigenvalues: nodes must be >= 2");
  if (tau == 0.0) return Eigen::EigenSolver<Eigen::MatrixXd>(A0 + A1, false).eigenvalues();
  const auto n = A0.rows();
  // Unknowns u_j ~ phi(theta_j) on theta_j = (tau / 2)(x_j - 1), x_j = cos(j pi / N): theta_0 = 0,
  // theta_N = -tau. Rows 1..N: the derivative of the collocation polynomial, (2 / tau) D_N; row 0: the
  // DDE itself, phi'(0) = A0 phi(0) + A1 phi(-tau) (the domain condition of the generator).
  const Eigen::MatrixXd D = chebyshev_differentiation(N) * (2.0 / tau);
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(n * (N + 1), n * (N + 1));
  G.block(0, 0, n, n) = A0;
  G.block(0, n * N, n, n) += A1;
  for (int i = 1; i <= N; ++i) {
    for (int j = 0; j <= N; ++j) G.block(n * i, n * j, n, n).diagonal().setConstant(D(i, j));
  }
  return Eigen::EigenSolver<Eigen::MatrixXd>(G, false).eigenvalues();
}

DdeSpectrum rightmost_dde_roots(const Eigen::Ref<const Eigen::MatrixXd>& A0,
                                const Eigen::Ref<const Eigen::MatrixXd>& A1, double tau, const DdeOptions& o,
                                std::span<const std::complex<double>> guesses) {
  check_dde(A0, A1, tau, "rightmost_dde_roots");
  check_dde_options(o);
  DdeSpectrum out;
  out.delay_s = tau;
  const Eigen::VectorXcd ev = dde_collocation_eigenvalues(A0, A1, tau, o.nodes);
  std::vector<cd> upper;
  for (const cd& l : ev) {
    if (l.imag() >= 0.0) upper.push_back(l);
  }
  std::sort(upper.begin(), upper.end(), [](const cd& a, const cd& b) { return a.real() > b.real(); });
  if (tau == 0.0) {
    // An ordinary differential equation: the eigenvalues are the roots.
    for (const cd& l : upper) out.roots.push_back({l, l, 0.0, true});
    out.roots = distinct_rightmost(std::move(out.roots));
    return out;
  }
  if (upper.size() > static_cast<std::size_t>(o.candidates))
    upper.resize(static_cast<std::size_t>(o.candidates));
  std::vector<cd> starts = upper;
  starts.insert(starts.end(), guesses.begin(), guesses.end());
  std::vector<DdeRoot> refined, unrefined;
  for (const cd& s0 : starts) {
    const DdeRoot r = refine_dde_root(A0, A1, tau, s0, o);
    (r.converged ? refined : unrefined).push_back(r);
  }
  if (refined.empty()) {
    for (const cd& l : upper) unrefined.push_back({l, l, std::numeric_limits<double>::quiet_NaN(), false});
    out.roots = distinct_rightmost(std::move(unrefined));
  } else {
    out.roots = distinct_rightmost(std::move(refined));
  }
  return out;
}

DdeDelayScan scan_dde_delays(const Eigen::Ref<const Eigen::MatrixXd>& A0, const DelayedMatrix& A1,
                             const std::vector<double>& delays, const DdeOptions& o,
                             const DdeProgress& progress) {
  check_dde_options(o);
  for (std::size_t i = 0; i < delays.size(); ++i) {
    if (!(delays[i] >= 0.0) || !std::isfinite(delays[i]) || (i > 0 && !(delays[i] > delays[i - 1]))) {
      throw std::invalid_argument("scan_dde_delays: the delays must be finite, >= 0 and increasing");
    }
  }
  DdeDelayScan out;
  std::vector<cd> previous;
  for (const double tau : delays) {
    DdeSpectrum sp = rightmost_dde_roots(A0, A1(tau), tau, o, previous);
    previous.clear();
    for (std::size_t k = 0; k < sp.roots.size() && k < static_cast<std::size_t>(o.candidates); ++k) {
      previous.push_back(sp.roots[k].s);
    }
    out.points.push_back(std::move(sp));
    if (progress) progress(out.points.back());
  }
  std::size_t i = 0;
  while (i < out.points.size() && out.points[i].rightmost_real() < 0.0) ++i;
  if (i == out.points.size()) return out;
  out.first_unstable_grid_delay_s = out.points[i].delay_s;
  if (i == 0) return out;

  // Refine between the last stable and the first unstable grid delay. g(tau) = Re of the root tracked by
  // Newton from the unstable end's rightmost root, each evaluation starting from the root at the nearest
  // delay evaluated so far; regula falsi with the Illinois modification.
  DdeCrossing c;
  c.bracket_low_s = out.points[i - 1].delay_s;
  c.bracket_high_s = out.points[i].delay_s;
  double hi = c.bracket_high_s, lo = c.bracket_low_s;
  cd s_hi = out.points[i].roots.front().s;
  DdeRoot r_lo = refine_dde_root(A0, A1(lo), lo, s_hi, o);
  cd s_lo = r_lo.s;
  double g_hi = s_hi.real(), g_lo = r_lo.converged ? s_lo.real() : 1.0;
  const bool tracked = r_lo.converged && g_lo < 0.0;
  if (!tracked) {
    // The branch does not continue to the stable end: bisect on the rightmost real part instead.
    s_lo = out.points[i - 1].roots.front().s;
    g_lo = out.points[i - 1].rightmost_real();
  }
  cd s_mid = s_hi;
  double mid = hi;
  int side = 0;
  for (int it = 0; it < 200 && hi - lo > 1e-14 * hi; ++it) {
    mid = tracked ? (lo * g_hi - hi * g_lo) / (g_hi - g_lo) : 0.5 * (lo + hi);
    if (!(mid > lo && mid < hi)) mid = 0.5 * (lo + hi);
    double g_mid;
    if (tracked) {
      const cd start = (mid - lo < hi - mid) ? s_lo : s_hi;
      const DdeRoot r = refine_dde_root(A0, A1(mid), mid, start, o);
      if (!r.converged) break;
      s_mid = r.s;
      g_mid = r.s.real();
    } else {
      const std::array<cd, 2> seeds{s_lo, s_hi};
      const DdeSpectrum sp = rightmost_dde_roots(A0, A1(mid), mid, o, seeds);
      s_mid = sp.roots.front().s;
      g_mid = sp.rightmost_real();
    }
    if (g_mid >= 0.0) {
      hi = mid;
      s_hi = s_mid;
      g_hi = g_mid;
      if (side == 1) g_lo *= 0.5;
      side = 1;
    } else {
      lo = mid;
      s_lo = s_mid;
      g_lo = g_mid;
      if (side == -1) g_hi *= 0.5;
      side = -1;
    }
    if (std::abs(g_mid) <= 1e-12 * (1.0 + std::abs(s_mid))) break;
  }
  c.delay_s = mid;
  c.root = s_mid;
  DdeOptions check = o;
  check.nodes = o.check_nodes > 0 ? o.check_nodes : 2 * o.nodes;
  c.check_nodes = check.nodes;
  const std::array<cd, 1> seed{s_mid};
  c.check_rightmost_real = rightmost_dde_roots(A0, A1(mid), mid, check, seed).rightmost_real();
  out.crossing = c;
  return out;
}

DdeDelayScan scan_tpf_delays(const Eigen::Ref<const Eigen::MatrixXd>& A,
                             const Eigen::Ref<const Eigen::MatrixXd>& B,
                             const Eigen::Ref<const Eigen::MatrixXd>& K, const std::vector<double>& delays_s,
                             const DdeOptions& options, const DdeProgress& progress) {
  if (A.rows() != A.cols() || B.rows() != A.rows() || K.rows() != B.cols() || K.cols() != A.cols()) {
    throw std::invalid_argument("scan_tpf_delays: A is " + std::to_string(A.rows()) + "x" +
                                std::to_string(A.cols()) + ", B " + std::to_string(B.rows()) + "x" +
                                std::to_string(B.cols()) + ", K " + std::to_string(K.rows()) + "x" +
                                std::to_string(K.cols()) + ": need A n x n, B n x m, K m x n");
  }
  const Eigen::MatrixXd Am = A, BK = B * K;
  // (4.5): u(t) = K e^{AD} x(t), delayed by D in (4.1).
  const DelayedMatrix a1 = [Am, BK](double D) -> Eigen::MatrixXd { return BK * numerics::expm(Am * D); };
  return scan_dde_delays(A, a1, delays_s, options, progress);
}

}  // namespace amb::control
