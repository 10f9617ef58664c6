#pragma once
// The H2 norm of a state feedback's closed loop minimized under a pole-assignment constraint: the unified
// gradient method of the dissertation's section 4.3.3, (4.36)-(4.42), as it stabilizes the anti-stable zero
// dynamics beta' = Gamma beta + Lambda zeta + Theta w with zeta = K_r beta:
//
//   J1(K_r) = ||K_r (sI - Gamma - Lambda K_r)^{-1} Theta||_2^2 = tr(Theta' P Theta)               (4.36)
//   (Gamma + Lambda K_r)' P + P (Gamma + Lambda K_r) = -K_r' K_r                                    (4.37)
//   min J1  s.t.  V^{-1} (Gamma + Lambda K_r) V = Lambda_r,                                         (4.38)
//           Gamma V - V Lambda_r = -Lambda U,  K_r = U V^{-1},  U free
//   dJ1/dK_r = 2 (K_r + Lambda' P) X                                                                (4.39)
//   (Gamma + Lambda K_r) X + X (Gamma + Lambda K_r)' = -Theta Theta'                                (4.40)
//   dJ1/dU = dJ1/dK_r V^{-T} + Lambda' Y'                                                           (4.41)
//   Y Gamma - Lambda_r Y = V^{-1} (dJ1/dK_r)' K_r                                                   (4.42)
//
// (4.39) as printed lacks the term 2 K_r X, which comes from K_r in the weight of (4.37); the gradient here
// has it (tests/numerics/h2_pole_assignment_test.cpp holds it to finite differences).
//
//   | matrix   | rows | cols |
//   |----------|------|------|
//   | Gamma    | k    | k    |
//   | Lambda   | k    | m    |
//   | Theta    | k    | s    |
//   | Lambda_r | k    | k    |   real block-diagonal, Hurwitz, no eigenvalue shared with Gamma
//   | U, K_r   | m    | k    |
//
// Method: steepest descent on U with a backtracking (Armijo) line search; K_r is invariant to the scale of U,
// so U is kept at unit Frobenius norm. The Sylvester equations by SLICOT SB04MD, the Lyapunov equations by
// SB03MD. Stops (converged) when the scale-free gradient ||dJ1/dU|| ||U|| / J1 is below `tolerance`, when J1
// has fallen by less than `stall` of itself over the last `stall_window` iterations (steepest descent creeps
// along a flat valley long after J1 has settled), or when no step lowers it (a minimum to rounding).
//
// Throws std::invalid_argument for sizes that do not agree or a Lambda_r that is not Hurwitz;
// std::runtime_error "... V is singular ..." when the starting U gives no invertible V (the pair
// (Gamma, Lambda) not controllable, or a bad start).
#include <Eigen/Dense>

namespace amb::numerics {

struct H2PoleAssignmentOptions {
  int max_iterations = 5000;
  double tolerance = 1e-6;
  double stall = 1e-6;  ///< J1's relative fall over stall_window iterations below which it has settled
  int stall_window = 50;
};

struct H2PoleAssignmentResult {
  Eigen::MatrixXd K, U;   ///< m x k
  double J1 = 0.0;        ///< (4.36) at K
  double J1_start = 0.0;  ///< at the starting U
  int iterations = 0;
  double gradient = 0.0;   ///< the scale-free gradient at the end
  bool converged = false;  ///< a stopping test met (else the iterations ran out)
};

/// J1 and its gradient in U at one U (what an iteration evaluates; for tests). Throws as above.
struct H2PoleAssignmentPoint {
  Eigen::MatrixXd K, V, gradient_U, gradient_K;
  double J1 = 0.0;
};
H2PoleAssignmentPoint evaluate_h2_pole_assignment(const Eigen::Ref<const Eigen::MatrixXd>& Gamma,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& Lambda,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& Theta,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& Lambda_r,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& U);

H2PoleAssignmentResult minimize_h2_pole_assignment(const Eigen::Ref<const Eigen::MatrixXd>& Gamma,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& Lambda,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& Theta,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& Lambda_r,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& U0,
                                                   const H2PoleAssignmentOptions& options = {});

/// Lambda_r of the dissertation's choice (section 6.1.1): the stable eigenvalues of Gamma kept, the
/// anti-stable ones mirrored (real part times -1); a mirrored real part above -min_decay (an eigenvalue on
/// or near the imaginary axis) becomes -min_decay, the next such -1.1 min_decay, and so on (distinct poles
/// for repeated eigenvalues such as a rigid body's double zero). Real block-diagonal: a 1x1 block per real
/// eigenvalue, [a b; -b a] per pair a +- ib.
Eigen::MatrixXd mirrored_poles(const Eigen::Ref<const Eigen::MatrixXd>& Gamma, double min_decay);

}  // namespace amb::numerics
