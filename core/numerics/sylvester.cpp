#include "core/numerics/sylvester.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;

using SylvesterRoutine = void (*)(const int*, const int*, double*, const int*, double*, const int*, double*,
                                  const int*, double*, const int*, int*, double*, const int*, int*);

MatrixXd call_sb04(const char* fn, const char* routine, SylvesterRoutine solve, int ldwork_min_n_coeff,
                   const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                   const Eigen::Ref<const MatrixXd>& C) {
  detail::require_square(fn, "A", A);
  detail::require_square(fn, "B", B);
  detail::require_shape(fn, "C", C, A.rows(), B.rows(), "(rows of A x columns of B)");
  detail::require_finite(fn, "A", A);
  detail::require_finite(fn, "B", B);
  detail::require_finite(fn, "C", C);
  const int n = static_cast<int>(A.rows());
  const int m = static_cast<int>(B.rows());
  if (n == 0 || m == 0) return MatrixXd::Zero(n, m);
  MatrixXd a = A, b = B, c = C, z(m, m);
  std::vector<int> iwork(4 * static_cast<std::size_t>(n));
  // Documented minimum MAX(1, 2N^2 + kN, 5M, N+M) (k = 8 for SB04MD, 9 for SB04QD), plus room for the
  // BLAS-3 path (N*M) and blocked LAPACK.
  const int ldwork = std::max({1, 2 * n * n + ldwork_min_n_coeff * n, 5 * m, n + m}) + n * m + 64 * (n + m);
  std::vector<double> dwork(ldwork);
  const int lda = detail::ld(n), ldb = detail::ld(m);
  int info = 0;
  solve(&n, &m, a.data(), &lda, b.data(), &ldb, c.data(), &lda, z.data(), &ldb, iwork.data(), dwork.data(),
        &ldwork, &info);
  if (info > m) {
    detail::throw_slicot(fn, routine, info,
                         "singular system while solving for column " + std::to_string(info - m) +
                             " of X: A and B have eigenvalues violating the solvability condition");
  }
  if (info > 0) detail::throw_slicot(fn, routine, info, "the QR algorithm failed to converge");
  if (info < 0) detail::throw_slicot(fn, routine, info, "illegal argument");
  return c;
}

}  // namespace

MatrixXd solve_sylvester(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                         const Eigen::Ref<const MatrixXd>& C) {
  return call_sb04("solve_sylvester", "SB04MD", &sb04md_, 8, A, B, C);
}

MatrixXd solve_discrete_sylvester(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                                  const Eigen::Ref<const MatrixXd>& C) {
  return call_sb04("solve_discrete_sylvester", "SB04QD", &sb04qd_, 9, A, B, C);
}

}  // namespace amb::numerics
