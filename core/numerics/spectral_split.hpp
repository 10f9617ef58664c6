#pragma once
// The split of a matrix into its anti-stable and stable parts by a similarity (SLICOT TB01KD, the additive
// spectral decomposition of Safonov, Jonckheere, Verma and Limebeer 1987): for A (n x n) and a boundary
// alpha,
//
//   U^{-1} A U = [ A_a  0  ]     eig(A_a): Re(lambda) > alpha   (k x k, the anti-stable part)
//                [ 0    A_s]     eig(A_s): Re(lambda) <= alpha  ((n - k) x (n - k))
//
// both blocks in real Schur form. The dissertation's Assumption 6 (section 4.3, (4.29)) is this split of the
// zero dynamics with alpha just below 0: T^beta = U^{-1}.
//
// Throws std::invalid_argument for a non-square or non-finite A; std::runtime_error naming TB01KD and INFO
// when the Schur form fails or the two blocks cannot be separated (eigenvalues too close to each other
// across the boundary).
#include <Eigen/Dense>

namespace amb::numerics {

struct SpectralSplit {
  Eigen::MatrixXd U, U_inv;  ///< n x n: A = U diag(A_a, A_s) U^{-1}
  Eigen::MatrixXd A_a, A_s;  ///< k x k and (n - k) x (n - k)
  int anti_stable = 0;       ///< k
};

SpectralSplit split_spectrum(const Eigen::Ref<const Eigen::MatrixXd>& A, double alpha);

}  // namespace amb::numerics
