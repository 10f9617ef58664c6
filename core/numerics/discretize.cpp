#include "core/numerics/discretize.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {

using Eigen::MatrixXd;

MatrixXd expm(const Eigen::Ref<const MatrixXd>& A) {
  detail::require_square("expm", "A", A);
  detail::require_finite("expm", "A", A);
  if (A.rows() == 0) return MatrixXd(0, 0);
  const MatrixXd a = A;
  return a.exp();
}

Discretized c2d_zoh(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B, double Ts) {
  constexpr const char* fn = "c2d_zoh";
  detail::require_square(fn, "A", A);
  detail::require_shape(fn, "B", B, A.rows(), -1, "(rows of A)");
  detail::require_finite(fn, "A", A);
  detail::require_finite(fn, "B", B);
  if (!std::isfinite(Ts) || Ts <= 0.0) {
    throw std::invalid_argument(std::string(fn) + ": Ts = " + std::to_string(Ts) + ": must be > 0");
  }
  const long n = A.rows(), m = B.cols();
  // Van Loan: expm([[A, B], [0, 0]] Ts) = [[Ad, Bd], [0, I]].
  MatrixXd M = MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * Ts;
  M.topRightCorner(n, m) = B * Ts;
  const MatrixXd E = expm(M);
  return Discretized{E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

StateSpace c2d_zoh(const StateSpace& sys, double Ts) {
  sys.validate();
  if (sys.is_discrete()) {
    throw std::invalid_argument("c2d_zoh: the system is already discrete (Ts = " + std::to_string(sys.Ts) +
                                ")");
  }
  Discretized d = c2d_zoh(sys.A, sys.B, Ts);
  StateSpace out = sys;
  out.A = std::move(d.Ad);
  out.B = std::move(d.Bd);
  out.Ts = Ts;
  return out;
}

}  // namespace amb::numerics
