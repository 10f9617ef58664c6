#pragma once
// Diagonal balancing by similarity transformations (no change of the eigenvalues or of the input-output
// behaviour), for the badly scaled models of the rig: modal states in metres beside electronics states in
// volts, predictors with large gains.
//
//   balance_matrix:  A_b = T^-1 A T,   T = diag(scale)                        (LAPACK DGEBAL, JOB = 'S')
//   balance_states:  x = T x_b,  (T^-1 A T, T^-1 B, C T, D)                   (SLICOT TB01ID, JOB = 'A')
//
// The scale factors are powers of the machine radix, so the scaling itself adds no rounding error.
#include <Eigen/Dense>

#include "core/numerics/state_space.hpp"

namespace amb::numerics {

struct BalancedMatrix {
  Eigen::MatrixXd A;      ///< T^-1 A T (n x n)
  Eigen::VectorXd scale;  ///< diagonal of T (n)
};

/// DGEBAL with JOB = 'S' (scaling only, no permutation) of a square A. Throws std::invalid_argument for a
/// non-square A, std::runtime_error naming DGEBAL if it fails.
BalancedMatrix balance_matrix(const Eigen::Ref<const Eigen::MatrixXd>& A);

/// The same system in diagonally scaled state coordinates: [A B; C 0] balanced so that rows and columns
/// have comparable norms; the input-output behaviour is unchanged and state names are dropped. The
/// Riccati equations of LQG and H-infinity synthesis on the rotor models are ill-conditioned (cond(X) ~
/// 1e22) in raw modal coordinates and well-conditioned in these. Throws std::runtime_error naming TB01ID.
StateSpace balance_states(const StateSpace& sys);

}  // namespace amb::numerics
