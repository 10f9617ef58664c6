#pragma once
// The stability conditions of the truncated predictor feedback (TPF) law, dissertation Theorem 4.1.1.
//
// For dx/dt = A x + B u(t - D), 0 <= D <= Dbar, the TPF law u = K e^{A D} x with K = -B' W^-1 (4.8)
// is asymptotically stable if W > 0 and scalars alpha > 0, omega > 0 satisfy
//
//   (4.9a)  alpha W - B B' >= 0
//   (4.9b)  (A - omega/2 I) W + W (A - omega/2 I)' < 0
//   (4.9c)  (A + c I) W + W (A + c I)' < B B',    c = alpha^3 Dbar / (2 omega) e^{omega Dbar} (e^{omega Dbar}
//   - 1)
//
//   | matrix | rows | cols |
//   |--------|------|------|
//   | A      | n    | n    |
//   | B      | n    | m    |
//   | W      | n    | n    |   symmetric positive definite
//   | K      | m    | n    |
//
// The conditions are checked by eigenvalues (Eigen's SelfAdjointEigenSolver) in the coordinates x = L z
// with W = L L' (Cholesky), where W becomes I, A_z = L^-1 A L and B_z = L^-1 B; a congruence keeps the
// signs of the eigenvalues (Sylvester's law of inertia), so the test is exact, and the margins become
// independent of the state scaling, however ill-conditioned W is. Each margin is the smallest
// eigenvalue of the matrix that must be positive (semi)definite there, divided by the sum of the
// 2-norms of the terms that make it up.
//
// Throws std::invalid_argument when the matrices do not fit together (A not square, B or W of the wrong
// size) or contain non-finite entries.
#include <Eigen/Dense>

namespace amb::tpf {

/// 2 c of (4.9c): alpha^3 Dbar / omega * (e^{2 omega Dbar} - e^{omega Dbar}), the term that multiplies W.
double tpf_delay_term(double alpha, double omega, double delay_s);

/// f = tpf_delay_term(alpha, omega, D) and its partial derivatives, the coefficients of the linearised
/// (5.1c). With h1 = e^{2 omega D} - e^{omega D}, h2 = 2 e^{2 omega D} - e^{omega D}:
///   df/dalpha = 3 alpha^2 D h1 / omega,   df/dD = alpha^3 h1 / omega + alpha^3 D h2,
///   df/domega = alpha^3 D / omega (D h2 - h1 / omega).
/// (5.1c) prints the d_omega coefficient as alpha^3 D / omega (h2 - h1), which is not the derivative
/// (its units differ from the other terms'); tests/tpf checks these against finite differences.
struct DelayTermLinearisation {
  double f = 0.0, df_dalpha = 0.0, df_domega = 0.0, df_ddelay = 0.0;
};
DelayTermLinearisation linearise_tpf_delay_term(double alpha, double omega, double delay_s);

struct TpfConditionMargins {
  double w = 0.0;  ///< lambda_min(W) / lambda_max(W)                     (W > 0)
  double a = 0.0;  ///< lambda_min(alpha I - B_z B_z'), relative          (4.9a), must be >= -kTolerance
  double b = 0.0;  ///< lambda_min(omega I - A_z - A_z'), relative        (4.9b), must be > 0
  double c = 0.0;  ///< lambda_min(B_z B_z' - A_z - A_z' - 2c I), rel.    (4.9c), must be > 0
  /// Round-off allowance for the non-strict (4.9a).
  static constexpr double kTolerance = 1e-9;
  /// min(a, b, c): the conditions' own margin (w, an inverse condition number, only has to be > 0).
  double min() const;
  bool satisfied() const;
};

TpfConditionMargins tpf_condition_margins(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                          const Eigen::Ref<const Eigen::MatrixXd>& B,
                                          const Eigen::Ref<const Eigen::MatrixXd>& W, double alpha,
                                          double omega, double delay_s);

/// True if W, alpha, omega and Dbar = delay_s satisfy (4.9) (alpha, omega > 0, delay_s >= 0 required,
/// else false). If `margin` is given it receives TpfConditionMargins::min() (negative when a condition
/// fails; -1 when W is not positive definite or a scalar is out of range).
bool verify_tpf_conditions(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B,
                           const Eigen::Ref<const Eigen::MatrixXd>& W, double alpha, double omega,
                           double delay_s, double* margin = nullptr);

/// K = -B' W^-1 (4.8), by a Cholesky (LLT) solve; throws std::invalid_argument if W is not positive
/// definite.
Eigen::MatrixXd tpf_gain(const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const Eigen::Ref<const Eigen::MatrixXd>& W);

}  // namespace amb::tpf
