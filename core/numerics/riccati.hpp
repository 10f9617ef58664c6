#pragma once
// Algebraic Riccati equations, LQR and the discrete Kalman gain, via SLICOT SB02OD.
//
// Continuous (CARE), SB02OD with DICO='C':
//   A'X + X A - X B R^-1 B' X + Q = 0,          K = R^-1 B' X
// Discrete (DARE), SB02OD with DICO='D':
//   A'X A - X - A'X B (R + B'X B)^-1 B'X A + Q = 0,   K = (R + B'X B)^-1 B'X A
//
//   | matrix | rows | cols |
//   |--------|------|------|
//   | A      | n    | n    |
//   | B      | n    | m    |
//   | Q      | n    | n    |   symmetric positive semidefinite
//   | R      | m    | m    |   symmetric positive definite
//   | X      | n    | n    |   stabilizing solution, symmetric PSD
//   | K      | m    | n    |
//
// Preconditions: (A, B) stabilizable, (Q^1/2, A) without unobservable modes on the imaginary axis
// (continuous) or the unit circle (discrete).
// Throws std::invalid_argument on a dimension mismatch or non-finite entries; std::runtime_error naming
// SB02OD and its INFO when the solver fails (e.g. no stabilizing solution).
// R must be symmetric positive definite for the CARE (checked; std::invalid_argument otherwise); for the
// DARE R + B'XB must be (checked after the solve). Only the symmetric parts of Q and R are used.
// residual: relative Frobenius residual computed after the solve, ||res||_F divided by the sum of the
// Frobenius norms of the terms (CARE: 2||A'X|| + ||XBK|| + ||Q||; DARE: ||A'XA|| + ||X|| + ||A'XBK|| +
// ||Q||), so about 1e-15 for a well-conditioned problem.
#include <Eigen/Dense>

namespace amb::numerics {

struct RiccatiResult {
  Eigen::MatrixXd X;
  Eigen::MatrixXd K;
  double residual = 0;
};

RiccatiResult solve_care(const Eigen::Ref<const Eigen::MatrixXd>& A,
                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                         const Eigen::Ref<const Eigen::MatrixXd>& R);

RiccatiResult solve_dare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                         const Eigen::Ref<const Eigen::MatrixXd>& R);

/// State-feedback gain for u = -K x minimizing the quadratic cost; S is the Riccati solution.
struct LqrResult {
  Eigen::MatrixXd K, S;
};

/// Continuous LQR: J = int x'Q x + u'R u dt. Same dimensions/throws as solve_care.
LqrResult lqr(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R);

/// Discrete LQR: J = sum x'Q x + u'R u. Same dimensions/throws as solve_dare.
LqrResult dlqr(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
               const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R);

/// Steady-state discrete Kalman filter for
///   x[k+1] = A x[k] + B u[k] + G w[k],   y[k] = C x[k] + v[k],   E[ww'] = Qn, E[vv'] = Rn, E[wv'] = 0.
///
///   | matrix | rows | cols |
///   |--------|------|------|
///   | A      | n    | n    |
///   | G      | n    | g    |
///   | C      | p    | n    |
///   | Qn     | g    | g    |
///   | Rn     | p    | p    |   positive definite
///   | L      | n    | p    |
///   | M      | n    | p    |
///   | P      | n    | n    |
///
/// P is the a-priori (predicted) error covariance, the solution of the dual DARE
///   A P A' - P - A P C'(C P C' + Rn)^-1 C P A' + G Qn G' = 0    (solve_dare(A', C', G Qn G', Rn)).
/// Predictor form:  xhat[k+1|k] = A xhat[k|k-1] + B u[k] + L (y[k] - C xhat[k|k-1]),  L = A P C'(C P
/// C'+Rn)^-1 Filter form:     xhat[k|k]   = xhat[k|k-1] + M (y[k] - C xhat[k|k-1]),            M = P C'(C P
/// C'+Rn)^-1 Throws as solve_dare.
struct KalmanResult {
  Eigen::MatrixXd L;  ///< Predictor gain: xhat+ = A xhat + B u + L (y - C xhat).
  Eigen::MatrixXd M;  ///< Filter (current-estimate) gain.
  Eigen::MatrixXd P;  ///< A-priori steady-state error covariance.
};

KalmanResult dkalman(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& G,
                     const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::MatrixXd>& Qn,
                     const Eigen::Ref<const Eigen::MatrixXd>& Rn);

}  // namespace amb::numerics
