#include "core/numerics/spectral_split.hpp"

#include <algorithm>
#include <vector>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {

SpectralSplit split_spectrum(const Eigen::Ref<const Eigen::MatrixXd>& A, double alpha) {
  const char* fn = "split_spectrum";
  detail::require_square(fn, "A", A);
  detail::require_finite(fn, "A", A);
  const int n = static_cast<int>(A.rows());
  SpectralSplit r;
  if (n == 0) {
    r.U = r.U_inv = r.A_a = r.A_s = Eigen::MatrixXd::Zero(0, 0);
    return r;
  }
  Eigen::MatrixXd a = A, u(n, n), b(n, 1), c(1, n);
  b.setZero();
  c.setZero();
  std::vector<double> wr(static_cast<std::size_t>(n)), wi(static_cast<std::size_t>(n));
  const int ldwork = std::max(1, 3 * n) + 64 * n;
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  const int lda = detail::ld(n), one = 1, zero = 0;
  int ndim = 0, info = 0;
  tb01kd_("C", "U", "G", &n, &zero, &zero, &alpha, a.data(), &lda, b.data(), &lda, c.data(), &one, &ndim,
          u.data(), &lda, wr.data(), wi.data(), dwork.data(), &ldwork, &info, 1, 1, 1);
  if (info == 1) detail::throw_slicot(fn, "TB01KD", info, "the QR algorithm failed");
  if (info == 2) detail::throw_slicot(fn, "TB01KD", info, "the ordering of the real Schur form failed");
  if (info == 3)
    detail::throw_slicot(fn, "TB01KD", info, "the two blocks cannot be separated: eigenvalues too close");
  if (info < 0) detail::throw_slicot(fn, "TB01KD", info, "illegal argument");
  r.anti_stable = ndim;
  r.U = u;
  r.U_inv = u.inverse();
  r.A_a = a.topLeftCorner(ndim, ndim);
  r.A_s = a.bottomRightCorner(n - ndim, n - ndim);
  return r;
}

}  // namespace amb::numerics
