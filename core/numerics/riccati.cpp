#include "core/numerics/riccati.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;

const char* sb02od_meaning(int info) {
  switch (info) {
    case 1:
      return "the extended matrix pencil is singular";
    case 2:
      return "the QZ (or QR) algorithm failed";
    case 3:
      return "reordering of the generalized eigenvalues failed";
    case 4:
      return "after reordering, the leading eigenvalues are no longer stable (no stabilizing solution?)";
    case 5:
      return "the computed solution dimension is not N: no stabilizing solution";
    case 6:
      return "singular matrix while computing X: (A, B) not stabilizable or Q has unobservable "
             "modes on the stability boundary";
    default:
      return "illegal argument";
  }
}

void check_riccati_inputs(const char* fn, const Eigen::Ref<const MatrixXd>& A,
                          const Eigen::Ref<const MatrixXd>& B, const Eigen::Ref<const MatrixXd>& Q,
                          const Eigen::Ref<const MatrixXd>& R) {
  detail::require_square(fn, "A", A);
  const long n = A.rows();
  detail::require_shape(fn, "B", B, n, -1, "(rows of A)");
  const long m = B.cols();
  detail::require_shape(fn, "Q", Q, n, n, "(size of A)");
  detail::require_shape(fn, "R", R, m, m, "(columns of B)");
  detail::require_finite(fn, "A", A);
  detail::require_finite(fn, "B", B);
  detail::require_finite(fn, "Q", Q);
  detail::require_finite(fn, "R", R);
}

/// Solves the Riccati equation with SB02OD (JOBB='B', FACT='N', UPLO='U', JOBL='Z', SORT='S').
MatrixXd call_sb02od(const char* fn, char dico, const Eigen::Ref<const MatrixXd>& A,
                     const Eigen::Ref<const MatrixXd>& B, const Eigen::Ref<const MatrixXd>& Q,
                     const Eigen::Ref<const MatrixXd>& R) {
  const int n = static_cast<int>(A.rows());
  const int m = static_cast<int>(B.cols());
  const int p = 0;
  MatrixXd a = A, b = B;
  // SB02OD reads only the upper triangle; symmetrize so a slightly asymmetric input is treated as its
  // symmetric part rather than as its upper triangle.
  MatrixXd q = 0.5 * (Q + Q.transpose());
  MatrixXd r = 0.5 * (R + R.transpose());
  MatrixXd x = MatrixXd::Zero(n, n);
  const int lds = std::max(1, 2 * n + m);
  const int ldu = std::max(1, 2 * n);
  MatrixXd s(lds, lds), t(lds, std::max(1, 2 * n)), u(ldu, std::max(1, 2 * n));
  std::vector<double> alfar(std::max(1, 2 * n)), alfai(std::max(1, 2 * n)), beta(std::max(1, 2 * n));
  std::vector<int> iwork(std::max({1, m, 2 * n}));
  std::vector<int> bwork(std::max(1, 2 * n));
  // Minimum from the SB02OD documentation, times a margin for blocked LAPACK calls.
  const int ldwork_min = std::max({7 * (2 * n + 1) + 16, 16 * n, 2 * n + m, 3 * m});
  const int ldwork = 4 * ldwork_min + 64 * (2 * n + m);
  std::vector<double> dwork(ldwork);
  const int lda = detail::ld(n), ldb = detail::ld(n), ldq = detail::ld(n), ldr = detail::ld(m), ldl = 1;
  const int ldx = detail::ld(n);
  double rcond = 0.0;
  const double tol = 0.0;  // default: machine epsilon
  double l_dummy = 0.0;
  int info = 0;
  const char jobb = 'B', fact = 'N', uplo = 'U', jobl = 'Z', sort = 'S';
  sb02od_(&dico, &jobb, &fact, &uplo, &jobl, &sort, &n, &m, &p, a.data(), &lda, b.data(), &ldb, q.data(),
          &ldq, r.data(), &ldr, &l_dummy, &ldl, &rcond, x.data(), &ldx, alfar.data(), alfai.data(),
          beta.data(), s.data(), &lds, t.data(), &lds, u.data(), &ldu, &tol, iwork.data(), dwork.data(),
          &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1, 1);
  if (info != 0) detail::throw_slicot(fn, "SB02OD", info, sb02od_meaning(info));
  return 0.5 * (x + x.transpose());
}

/// Solves S Y = Rhs for symmetric positive definite S, with a clear error otherwise.
MatrixXd solve_spd(const char* fn, const char* what, const MatrixXd& S, const MatrixXd& rhs) {
  Eigen::LLT<MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) {
    throw std::invalid_argument(std::string(fn) + ": " + what + " is not symmetric positive definite");
  }
  return llt.solve(rhs);
}

}  // namespace

RiccatiResult solve_care(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                         const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R) {
  constexpr const char* fn = "solve_care";
  check_riccati_inputs(fn, A, B, Q, R);
  const MatrixXd Rs = 0.5 * (R + R.transpose());
  // Check R > 0 before SLICOT sees it: SB02OD would otherwise fail with a less telling INFO.
  solve_spd(fn, "R", Rs, MatrixXd::Identity(Rs.rows(), Rs.rows()));
  RiccatiResult out;
  out.X = call_sb02od(fn, 'C', A, B, Q, R);
  out.K = solve_spd(fn, "R", Rs, B.transpose() * out.X);
  const MatrixXd AtX = A.transpose() * out.X;
  const MatrixXd XBK = out.X * B * out.K;
  const MatrixXd res = AtX + AtX.transpose() - XBK + Q;
  const double scale = 2.0 * AtX.norm() + XBK.norm() + Q.norm();
  out.residual = res.norm() / std::max(scale, 1e-300);
  return out;
}

RiccatiResult solve_dare(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                         const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R) {
  constexpr const char* fn = "solve_dare";
  check_riccati_inputs(fn, A, B, Q, R);
  RiccatiResult out;
  out.X = call_sb02od(fn, 'D', A, B, Q, R);
  const MatrixXd BtX = B.transpose() * out.X;
  const MatrixXd S = 0.5 * (R + R.transpose()) + BtX * B;
  out.K = solve_spd(fn, "R + B'XB", 0.5 * (S + S.transpose()), BtX * A);
  const MatrixXd AtXA = A.transpose() * out.X * A;
  const MatrixXd cross = (BtX * A).transpose() * out.K;  // A'XB (R+B'XB)^-1 B'XA
  const MatrixXd res = AtXA - out.X - cross + Q;
  const double scale = AtXA.norm() + out.X.norm() + cross.norm() + Q.norm();
  out.residual = res.norm() / std::max(scale, 1e-300);
  return out;
}

LqrResult lqr(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
              const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R) {
  RiccatiResult r = solve_care(A, B, Q, R);
  return LqrResult{std::move(r.K), std::move(r.X)};
}

LqrResult dlqr(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
               const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R) {
  RiccatiResult r = solve_dare(A, B, Q, R);
  return LqrResult{std::move(r.K), std::move(r.X)};
}

KalmanResult dkalman(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& G,
                     const Eigen::Ref<const MatrixXd>& C, const Eigen::Ref<const MatrixXd>& Qn,
                     const Eigen::Ref<const MatrixXd>& Rn) {
  constexpr const char* fn = "dkalman";
  detail::require_square(fn, "A", A);
  const long n = A.rows();
  detail::require_shape(fn, "G", G, n, -1, "(rows of A)");
  detail::require_shape(fn, "C", C, -1, n, "(columns of A)");
  detail::require_shape(fn, "Qn", Qn, G.cols(), G.cols(), "(columns of G)");
  detail::require_shape(fn, "Rn", Rn, C.rows(), C.rows(), "(rows of C)");
  // Duality: the filter DARE is the control DARE for (A', C', G Qn G', Rn).
  const MatrixXd W = G * Qn * G.transpose();
  const RiccatiResult dual = solve_dare(A.transpose(), C.transpose(), 0.5 * (W + W.transpose()), Rn);
  KalmanResult out;
  out.P = dual.X;
  const MatrixXd S = C * out.P * C.transpose() + 0.5 * (Rn + Rn.transpose());
  // M = P C' S^-1  <=>  S M' = C P.
  out.M = solve_spd(fn, "C P C' + Rn", 0.5 * (S + S.transpose()), C * out.P).transpose();
  out.L = A * out.M;
  return out;
}

}  // namespace amb::numerics
