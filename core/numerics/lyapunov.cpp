#include "core/numerics/lyapunov.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;

/// SB03MD with JOB='X', FACT='N', TRANA='T': op(A) = A', so the solved equations are
///   A X + X A' = scale*C (DICO='C')  and  A X A' - X = scale*C (DICO='D'),  with C = -Q.
MatrixXd call_sb03md(const char* fn, char dico, const Eigen::Ref<const MatrixXd>& A,
                     const Eigen::Ref<const MatrixXd>& Q) {
  detail::require_square(fn, "A", A);
  detail::require_shape(fn, "Q", Q, A.rows(), A.rows(), "(size of A)");
  detail::require_finite(fn, "A", A);
  detail::require_finite(fn, "Q", Q);
  const int n = static_cast<int>(A.rows());
  if (n == 0) return MatrixXd(0, 0);
  MatrixXd a = A;
  MatrixXd u(n, n);
  MatrixXd c = -0.5 * (Q + Q.transpose());
  std::vector<double> wr(n), wi(n);
  std::vector<int> iwork(static_cast<std::size_t>(n) * n);
  const int ldwork = 2 * std::max(n * n, 3 * n) + 64 * n;
  std::vector<double> dwork(ldwork);
  const int lda = detail::ld(n);
  double scale = 1.0, sep = 0.0, ferr = 0.0;
  int info = 0;
  const char job = 'X', fact = 'N', trana = 'T';
  sb03md_(&dico, &job, &fact, &trana, &n, a.data(), &lda, u.data(), &lda, c.data(), &lda, &scale, &sep, &ferr,
          wr.data(), wi.data(), iwork.data(), dwork.data(), &ldwork, &info, 1, 1, 1, 1);
  if (info == n + 1) {
    detail::throw_slicot(fn, "SB03MD", info,
                         dico == 'C' ? "A and -A' have common or very close eigenvalues: the equation is "
                                       "singular or nearly so"
                                     : "A has (almost) reciprocal eigenvalues: the equation is singular or "
                                       "nearly so");
  }
  if (info > 0) detail::throw_slicot(fn, "SB03MD", info, "the QR algorithm failed to converge");
  if (info < 0) detail::throw_slicot(fn, "SB03MD", info, "illegal argument");
  MatrixXd x = c / scale;
  return 0.5 * (x + x.transpose());
}

}  // namespace

MatrixXd solve_continuous_lyapunov(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& Q) {
  return call_sb03md("solve_continuous_lyapunov", 'C', A, Q);
}

MatrixXd solve_discrete_lyapunov(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& Q) {
  return call_sb03md("solve_discrete_lyapunov", 'D', A, Q);
}

}  // namespace amb::numerics
