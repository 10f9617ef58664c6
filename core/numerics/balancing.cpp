#include "core/numerics/balancing.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {

BalancedMatrix balance_matrix(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  detail::require_square("balance_matrix", "A", A);
  BalancedMatrix b{A, Eigen::VectorXd(A.rows())};
  const int n = static_cast<int>(A.rows());
  if (n == 0) return b;
  int ilo = 0, ihi = 0, info = 0;
  dgebal_("S", &n, b.A.data(), &n, &ilo, &ihi, b.scale.data(), &info, 1);
  if (info != 0)
    throw std::runtime_error("balance_matrix: LAPACK DGEBAL failed, INFO = " + std::to_string(info));
  return b;
}

StateSpace balance_states(const StateSpace& sys) {
  sys.validate();
  StateSpace s = sys;
  const int n = s.states(), m = s.inputs(), p = s.outputs();
  if (n == 0) return s;
  double maxred = 0.0;  // SLICOT default: 10
  Eigen::VectorXd scale(n);
  int info = 0;
  const int lda = n, ldc = std::max(1, p);
  tb01id_("A", &n, &m, &p, &maxred, s.A.data(), &lda, s.B.data(), &lda, s.C.data(), &ldc, scale.data(), &info,
          1);
  if (info != 0)
    throw std::runtime_error("balance_states: SLICOT TB01ID failed with INFO = " + std::to_string(info));
  s.state_names.clear();
  return s;
}

}  // namespace amb::numerics
