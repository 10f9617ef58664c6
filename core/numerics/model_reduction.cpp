#include "core/numerics/model_reduction.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;

void require_stable(const char* fn, const StateSpace& sys) {
  sys.validate();
  if (!is_stable(sys)) {
    throw std::invalid_argument(
        std::string(fn) + ": the system is not " +
        (sys.is_discrete()
             ? "Schur (spectral radius " + std::to_string(spectral_radius(sys.A)) + " >= 1)"
             : "Hurwitz (spectral abscissa " + std::to_string(spectral_abscissa(sys.A)) + " >= 0)") +
        "; only stable systems are supported");
  }
}

}  // namespace

Eigen::VectorXd hankel_singular_values(const StateSpace& sys) {
  constexpr const char* fn = "hankel_singular_values";
  require_stable(fn, sys);
  const int n = sys.states(), m = sys.inputs(), p = sys.outputs();
  if (n == 0) return Eigen::VectorXd(0);
  if (m == 0 || p == 0) return Eigen::VectorXd::Zero(n);
  const char dico = sys.is_discrete() ? 'D' : 'C';
  const char equil = 'N';
  const double alpha = sys.is_discrete() ? 1.0 : 0.0;
  MatrixXd a = sys.A, b = sys.B, c = sys.C;
  const int lda = detail::ld(n), ldc = detail::ld(p);
  const int ldwork = 2 * (n * (std::max({n, m, p}) + 5) + n * (n + 1) / 2) + 64 * n;
  std::vector<double> dwork(ldwork);
  Eigen::VectorXd hsv = Eigen::VectorXd::Zero(n);
  int ns = 0, info = 0;
  ab13ad_(&dico, &equil, &n, &m, &p, &alpha, a.data(), &lda, b.data(), &lda, c.data(), &ldc, &ns, hsv.data(),
          dwork.data(), &ldwork, &info, 1, 1);
  if (info != 0) {
    const char* meaning = info == 1   ? "ordered real Schur form failed"
                          : info == 2 ? "stable/unstable separation failed"
                          : info == 3 ? "eigenvalues too close to the stability boundary"
                          : info == 4 ? "Hankel singular value computation failed"
                                      : "illegal argument";
    detail::throw_slicot(fn, "AB13AD", info, meaning);
  }
  if (ns != n) {
    throw std::invalid_argument(std::string(fn) + ": AB13AD found only " + std::to_string(ns) + " of " +
                                std::to_string(n) +
                                " states stable (eigenvalues near the stability boundary)");
  }
  return hsv;
}

StateSpace balanced_truncation(const StateSpace& sys, int order) {
  constexpr const char* fn = "balanced_truncation";
  require_stable(fn, sys);
  const int n = sys.states(), m = sys.inputs(), p = sys.outputs();
  if (order < 0 || order > n) {
    throw std::invalid_argument(std::string(fn) + ": order = " + std::to_string(order) + ": must be in [0, " +
                                std::to_string(n) + "]");
  }
  const char dico = sys.is_discrete() ? 'D' : 'C';
  const char job = 'B', equil = 'N', ordsel = 'F';
  MatrixXd a = sys.A, b = sys.B, c = sys.C;
  const int lda = detail::ld(n), ldc = detail::ld(p);
  const int ldwork = 2 * std::max(1, n * (2 * n + std::max({n, m, p}) + 5) + n * (n + 1) / 2) + 64 * n;
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(std::max(1, n));
  std::vector<double> hsv(std::max(1, n));
  int nr = order, iwarn = 0, info = 0;
  const double tol = 0.0;
  ab09ad_(&dico, &job, &equil, &ordsel, &n, &m, &p, &nr, a.data(), &lda, b.data(), &lda, c.data(), &ldc,
          hsv.data(), &tol, iwork.data(), dwork.data(), &ldwork, &iwarn, &info, 1, 1, 1, 1);
  if (info != 0) {
    const char* meaning = info == 1   ? "reduction of A to real Schur form failed"
                          : info == 2 ? "A is not stable"
                          : info == 3 ? "Hankel singular value computation failed"
                                      : "illegal argument";
    detail::throw_slicot(fn, "AB09AD", info, meaning);
  }
  StateSpace out;
  out.A = a.topLeftCorner(nr, nr);
  out.B = b.topRows(nr);
  out.C = c.leftCols(nr);
  out.D = sys.D;
  out.Ts = sys.Ts;
  out.input_names = sys.input_names;
  out.output_names = sys.output_names;
  // Balanced states are combinations of the original ones: their names no longer apply.
  return out;
}

StateSpace balanced_reduction_unstable(const StateSpace& sys, int order, double stability_margin) {
  constexpr const char* fn = "balanced_reduction_unstable";
  sys.validate();
  const int n = sys.states(), m = sys.inputs(), p = sys.outputs();
  if (order < 0 || order > n) {
    throw std::invalid_argument(std::string(fn) + ": order = " + std::to_string(order) + ": must be in [0, " +
                                std::to_string(n) + "]");
  }
  const char dico = sys.is_discrete() ? 'D' : 'C';
  const char job = 'B', equil = 'N', ordsel = 'F';  // AB09ND: 'B' = square-root SPA
  const double alpha = sys.is_discrete() ? 1.0 - stability_margin : -stability_margin;
  MatrixXd a = sys.A, b = sys.B, c = sys.C, d = sys.D;
  const int lda = detail::ld(n), ldc = detail::ld(p);
  const int ldwork = 2 * std::max(1, n * (2 * n + std::max({n, m, p}) + 5) + n * (n + 1) / 2) + 64 * n;
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(std::max(1, 2 * n));
  std::vector<double> hsv(std::max(1, n));
  int nr = order, ns = 0, iwarn = 0, info = 0;
  const double tol1 = 0.0, tol2 = 0.0;
  ab09nd_(&dico, &job, &equil, &ordsel, &n, &m, &p, &nr, &alpha, a.data(), &lda, b.data(), &lda, c.data(),
          &ldc, d.data(), &ldc, &ns, hsv.data(), &tol1, &tol2, iwork.data(), dwork.data(), &ldwork, &iwarn,
          &info, 1, 1, 1, 1);
  if (info != 0) {
    const char* meaning = info == 1   ? "reduction of A to real Schur form failed"
                          : info == 2 ? "separation of the stable part failed"
                          : info == 3 ? "Hankel singular value computation failed"
                                      : "illegal argument";
    detail::throw_slicot(fn, "AB09ND", info, meaning);
  }
  if (nr > order) {  // IWARN = 2: fewer states asked for than the unstable part has
    throw std::invalid_argument(std::string(fn) + ": order = " + std::to_string(order) + " is below the " +
                                std::to_string(n - ns) + " unstable modes, which are kept");
  }
  StateSpace out;
  out.A = a.topLeftCorner(nr, nr);
  out.B = b.topRows(nr);
  out.C = c.leftCols(nr);
  out.D = d;
  out.Ts = sys.Ts;
  out.input_names = sys.input_names;
  out.output_names = sys.output_names;
  return out;
}

}  // namespace amb::numerics
