#pragma once
// Lyapunov equations via SLICOT SB03MD (Bartels-Stewart / Schur method).
//
//   continuous:  A X + X A' + Q = 0        (SB03MD, DICO='C', TRANA='T' on op(A)=A')
//   discrete:    A X A' - X + Q = 0        (SB03MD, DICO='D')
//
//   | matrix | rows | cols |
//   |--------|------|------|
//   | A      | n    | n    |
//   | Q      | n    | n    |   symmetric (only symmetric Q is supported; it is symmetrized)
//   | X      | n    | n    |   symmetric
//
// Preconditions: continuous - no two eigenvalues of A with lambda_i + lambda_j = 0;
// discrete - no lambda_i * lambda_j = 1. A Hurwitz (Schur) and Q PSD give X PSD (gramians).
// Throws std::invalid_argument on dimension mismatch or non-finite entries; std::runtime_error naming
// SB03MD and INFO on solver failure (INFO > 0: Schur failure; also singular/near-singular equation).
#include <Eigen/Dense>

namespace amb::numerics {

Eigen::MatrixXd solve_continuous_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                          const Eigen::Ref<const Eigen::MatrixXd>& Q);

Eigen::MatrixXd solve_discrete_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                        const Eigen::Ref<const Eigen::MatrixXd>& Q);

}  // namespace amb::numerics
