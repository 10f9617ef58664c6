#pragma once
// Sylvester equations via SLICOT (Hessenberg-Schur method).
//
//   continuous:  A X + X B = C          (SB04MD)
//   discrete:    A X B + X = C          (SB04QD)
//
//   | matrix | rows | cols |
//   |--------|------|------|
//   | A      | n    | n    |
//   | B      | m    | m    |
//   | C      | n    | m    |
//   | X      | n    | m    |
//
// Output-regulator equations X S = A X + B U + P are rewritten by the caller as
// (-A) X + X S = B U + P.
// Preconditions: continuous - lambda_i(A) + mu_j(B) != 0 for all i, j; discrete -
// lambda_i(A) mu_j(B) != -1.
// Throws std::invalid_argument on dimension mismatch or non-finite entries; std::runtime_error naming
// the SLICOT routine and INFO (e.g. INFO > m: singular system) on failure.
#include <Eigen/Dense>

namespace amb::numerics {

Eigen::MatrixXd solve_sylvester(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                const Eigen::Ref<const Eigen::MatrixXd>& B,
                                const Eigen::Ref<const Eigen::MatrixXd>& C);

Eigen::MatrixXd solve_discrete_sylvester(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                                         const Eigen::Ref<const Eigen::MatrixXd>& C);

}  // namespace amb::numerics
