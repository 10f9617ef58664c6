#pragma once
// Characteristic roots of the linear delay differential equation with one discrete delay tau >= 0,
//
//   x'(t) = A0 x(t) + A1 x(t - tau),     det M(s) = 0,   M(s) = s I - A0 - A1 e^{-s tau},
//
//   | matrix | size  |
//   |--------|-------|
//   | A0     | n x n |
//   | A1     | n x n |
//
// The rightmost roots are found by the pseudospectral (Chebyshev collocation) discretisation of the
// infinitesimal generator (D. Breda, S. Maset, R. Vermiglio, "Pseudospectral differencing methods for
// characteristic roots of delay differential equations", SIAM J. Sci. Comput. 27 (2005) 482-495): its
// n (N + 1) eigenvalues (Eigen) approximate the rightmost roots, and each is refined by Newton's method on
// the determinant,
//
//   s <- s - 1 / tr(M(s)^-1 M'(s)),     M'(s) = I + tau e^{-s tau} A1.
//
// scan_dde_delays follows the rightmost roots over a grid of delays and refines the first crossing of the
// imaginary axis: the exact delay margin of the equation. (The TPF closed loop that amb-design margin
// analyses with it is in core/design/delay_margin.hpp.)
#include <Eigen/Dense>
#include <complex>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace amb::numerics {

struct DdeOptions {
  int nodes = 12;      ///< Chebyshev nodes N of the collocation (matrix size n (N + 1)); >= 2
  int candidates = 8;  ///< rightmost collocation eigenvalues (Im >= 0) refined by Newton
  int newton_iterations = 60;
  double newton_tolerance = 1e-13;  ///< relative step |ds| / (1 + |s|)
  /// The crossing found by scan_dde_delays is checked with a collocation of check_nodes nodes
  /// (0: 2 * nodes): its rightmost root must lie on the imaginary axis.
  int check_nodes = 0;
};

struct DdeRoot {
  std::complex<double> s;            ///< Im s >= 0 (the conjugate is a root as well)
  std::complex<double> collocation;  ///< the collocation eigenvalue (or start) Newton began from
  double residual =
      std::numeric_limits<double>::quiet_NaN();  ///< sigma_min(M(s)) / (|s| + |A0| + |A1| |e^{-s tau}|)
  bool converged = false;
};

struct DdeSpectrum {
  double delay_s = 0.0;
  std::vector<DdeRoot> roots;  ///< distinct, rightmost first; converged ones only (if any converged)
  double rightmost_real() const {
    return roots.empty() ? std::numeric_limits<double>::quiet_NaN() : roots.front().s.real();
  }
};

/// Newton's method on det(s I - A0 - A1 e^{-s tau}) = 0 from s0.
DdeRoot refine_dde_root(const Eigen::Ref<const Eigen::MatrixXd>& A0,
                        const Eigen::Ref<const Eigen::MatrixXd>& A1, double delay_s, std::complex<double> s0,
                        const DdeOptions& options = {});

/// The collocation eigenvalues (all n (N + 1) of them, unsorted) for tau > 0; for tau = 0 the eigenvalues
/// of A0 + A1.
Eigen::VectorXcd dde_collocation_eigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& A0,
                                             const Eigen::Ref<const Eigen::MatrixXd>& A1, double delay_s,
                                             int nodes);

/// The rightmost characteristic roots at delay tau >= 0: collocation, then Newton from the `candidates`
/// rightmost eigenvalues and from `guesses` (e.g. the roots at a neighbouring delay). tau = 0: the
/// eigenvalues of A0 + A1. Throws std::invalid_argument for bad sizes, tau < 0 or bad options.
DdeSpectrum rightmost_dde_roots(const Eigen::Ref<const Eigen::MatrixXd>& A0,
                                const Eigen::Ref<const Eigen::MatrixXd>& A1, double delay_s,
                                const DdeOptions& options = {},
                                std::span<const std::complex<double>> guesses = {});

struct DdeCrossing {
  double delay_s =
      std::numeric_limits<double>::quiet_NaN();  ///< the first delay where the rightmost real part reaches 0
  std::complex<double> root;                     ///< the root on the imaginary axis there (j omega)
  double bracket_low_s =
      std::numeric_limits<double>::quiet_NaN();  ///< grid delays around it (stable, unstable)
  double bracket_high_s = std::numeric_limits<double>::quiet_NaN();
  double check_rightmost_real =
      std::numeric_limits<double>::quiet_NaN();  ///< rightmost real part at delay_s with options.check_nodes
  int check_nodes = 0;
};

struct DdeDelayScan {
  std::vector<DdeSpectrum> points;                    ///< one per delay, in the order given
  std::optional<double> first_unstable_grid_delay_s;  ///< first grid delay with rightmost real part >= 0
  std::optional<DdeCrossing> crossing;                ///< refined, when a stable grid delay precedes it
};

/// A1 as a function of the delay (the TPF's B K e^{AD} changes with D).
using DelayedMatrix = std::function<Eigen::MatrixXd(double delay_s)>;
using DdeProgress = std::function<void(const DdeSpectrum&)>;

/// Rightmost roots over `delays_s` (increasing, >= 0), each seeded with the previous delay's roots, and
/// the first crossing of the imaginary axis refined by regula falsi (Illinois) on the real part of the
/// tracked root, then checked by a finer collocation.
DdeDelayScan scan_dde_delays(const Eigen::Ref<const Eigen::MatrixXd>& A0, const DelayedMatrix& A1,
                             const std::vector<double>& delays_s, const DdeOptions& options = {},
                             const DdeProgress& progress = {});

}  // namespace amb::numerics
