#include "core/numerics/dde_roots.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace amb::numerics {

using cd = std::complex<double>;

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

}  // namespace amb::numerics
