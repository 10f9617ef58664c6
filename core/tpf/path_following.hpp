#pragma once
// Maximisation of the delay bound Dbar of the TPF law by LMI path-following (dissertation 5.1.1).
//
// The conditions (4.9) are bilinear in (W, alpha, omega, Dbar). Starting from a point that satisfies them,
// each iteration solves the linearised LMIs (5.1a)-(5.1c) in the increments (dW, d_alpha, d_omega, dD),
// with the step bounds (5.1d)-(5.1g) of relative size h_step, for the switching objective (5.2):
//
//   iteration i (counted over accepted steps):  i mod 3 == 0: maximise dD,
//                                               i mod 3 == 1: minimise d_omega,
//                                               i mod 3 == 2: minimise d_alpha.
//
// The new point is checked against (4.9) by eigenvalues (verify_tpf_conditions); a point that fails is
// not taken and h_step is halved. The first point's W is found by an SDP in W at (alpha0, omega0, D0),
// where (4.9) is linear in W; the method is local, so by default it is run from two such W (TpfStart)
// and the larger Dbar is kept.
//
// Linearisation: f(alpha, omega, D) = alpha^3 D / omega (e^{2 omega D} - e^{omega D}) is the term 2c of
// (4.9c); its first-order expansion (linearise_tpf_delay_term in tpf_conditions.hpp) gives (5.1c). We
// use the true derivative with respect to omega, which differs from the coefficient printed in (5.1c)
// (see there). Every step is checked against the exact (4.9) either way.
//
// Numerics: each linearised problem is solved in the state coordinates x = L z with W0 = L L'
// (Cholesky), where W0 = I; (4.9) and (5.1) are invariant under this congruence. The scalar increments
// are relative to alpha0, omega0 and D0. The strict inequalities are imposed with a small margin
// (TpfOptions::lmi_margin relative to each LMI's constant term, but never more than half of the current
// point's own margin, so that the zero step is always feasible).
#include <functional>
#include <string>

#include "core/tpf/sdp.hpp"

namespace amb::tpf {

struct TpfOptions {
  double alpha0 = 1000.0;      ///< Initial alpha (dissertation 5.1.2).
  double omega0 = 1000.0;      ///< Initial omega [rad/s].
  double delay0_s = 6.0e-6;    ///< Initial Dbar [s].
  double h_step0 = 0.2;        ///< Initial relative step bound of (5.1d)-(5.1g).
  double h_step_min = 1.0e-3;  ///< Stop when h_step falls below this floor.
  /// h_step is multiplied by this after each accepted step (capped at h_step0). 1 keeps the
  /// dissertation's rule (h_step only ever shrinks).
  double h_step_growth = 1.0;
  int max_iterations = 300;  ///< Stop after this many linearised problems (accepted or not).
  /// Stop when Dbar grew by less than stall_tolerance (relative) over the last stall_iterations iterations.
  int stall_iterations = 30;
  double stall_tolerance = 1.0e-3;
  double lmi_margin = 1.0e-7;  ///< Relative margin of the strict LMIs (see the header comment).
  /// Adds dD >= 0 to every linearised problem, so that the accepted path never loses delay bound (the
  /// omega and alpha steps of (5.2) then move along the current Dbar or beyond it).
  bool monotone_delay = true;
  /// The path-following is a local method and where it ends depends on the starting W (alpha0, omega0,
  /// D0 fix only the scalars). When true, it runs from both starts of TpfStart and keeps the larger Dbar;
  /// a start whose SDP fails is skipped.
  bool try_both_starts = true;
  SdpOptions sdp;

  /// Throws amb::ConfigError naming the option and its value, e.g. "tpf.h_step0 = -1: must be in (0, 1)".
  void validate() const;
};

/// Reported after every iteration.
struct TpfProgress {
  std::string start;       ///< The starting W of this run ("shift" or "margin", see TpfStart).
  int iteration = 0;       ///< 1-based count of linearised problems solved so far in this run.
  bool accepted = false;   ///< The new point passed (4.9) and was taken.
  std::string objective;   ///< "delay", "omega" or "alpha" (5.2).
  std::string sdp_status;  ///< Outcome of the linearised SDP.
  double delay_s = 0.0;    ///< Current (accepted) Dbar [s].
  double alpha = 0.0;
  double omega = 0.0;
  double h_step = 0.0;    ///< Step bound for the next iteration.
  double margin = 0.0;    ///< Smallest relative margin of (4.9) at the current point.
  double fraction = 0.0;  ///< Progress towards the iteration limit or the h_step floor, in [0, 1].
  double elapsed_s = 0.0;
  double eta_s = 0.0;  ///< Upper estimate of the remaining wall time.
};
using TpfProgressCallback = std::function<void(const TpfProgress&)>;

struct TpfDesign {
  Eigen::MatrixXd A, B;                               ///< The design model.
  Eigen::MatrixXd W;                                  ///< n x n, positive definite.
  Eigen::MatrixXd K;                                  ///< m x n, K = -B' W^-1 (4.8).
  double alpha = 0.0, omega = 0.0, delay_s = 0.0;     ///< delay_s is the achieved Dbar.
  double alpha0 = 0.0, omega0 = 0.0, delay0_s = 0.0;  ///< The starting point.
  /// One row per accepted iteration: Dbar [s], alpha, omega.
  Eigen::MatrixXd path;
  std::string start;           ///< The starting W of the run kept ("shift" or "margin", see TpfStart).
  int iterations = 0;          ///< Linearised problems solved in the run kept.
  int accepted = 0;            ///< Of which accepted (= rows of path).
  int total_iterations = 0;    ///< Over all runs (see TpfOptions::try_both_starts).
  std::string skipped_starts;  ///< Why a start was not used (empty if every start ran).
  double h_step = 0.0;         ///< Final step bound.
  std::string stop_reason;
  double margin = 0.0;  ///< Smallest relative margin of (4.9) at the final point (> 0).
  double wall_time_s = 0.0;
};

/// How the starting W is chosen at fixed (alpha0, omega0, D0), where (4.9) is linear in W; both use
/// W <= I in balanced coordinates (LAPACK DGEBAL) to fix the scale.
enum class TpfStart {
  /// The W with the largest shift s such that omega W - A W - W A' >= s W and
  /// B B' - (A + cI) W - W (A + cI)' >= s W (coordinate-free margins; bisection on s over SDP
  /// feasibility problems). Robust on badly scaled models such as the rotor.
  kShift,
  /// The W that maximises t with those two matrices >= t I (one SDP). On the beam it leads the path to
  /// a larger Dbar; on the rotor its W is too ill-conditioned for the steps.
  kMargin,
};
const char* to_string(TpfStart start);

/// W satisfying (4.9) at fixed alpha, omega, Dbar. Throws amb::ConfigError if none is found, naming
/// alpha, omega and Dbar (for example when A has a pole with real part >= omega / 2, or an unstable
/// mode that B does not reach).
Eigen::MatrixXd find_initial_tpf_w(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                   const Eigen::Ref<const Eigen::MatrixXd>& B, double alpha, double omega,
                                   double delay_s, TpfStart method = TpfStart::kShift,
                                   const SdpOptions& sdp = {});

/// Runs the path-following. Throws amb::ConfigError for a bad model (shapes, non-finite entries) or
/// options, or when no starting point satisfies (4.9). `progress` (may be empty) is called after every
/// iteration from the calling thread.
TpfDesign design_tpf_path_following(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                    const Eigen::Ref<const Eigen::MatrixXd>& B, const TpfOptions& options,
                                    const TpfProgressCallback& progress = {});

/// Writes W, K, alpha, omega, Dbar, A, B, path (rows: Dbar, alpha, omega) and, for information,
/// start (1x3: D0, alpha0, omega0), iterations, accepted, h_step, margin to a MAT 5 file.
/// Throws amb::ConfigError if the file cannot be written.
void write_tpf_design(const std::string& path, const TpfDesign& design);

}  // namespace amb::tpf
