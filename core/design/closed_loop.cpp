#include "core/design/closed_loop.hpp"

#include <cmath>
#include <stdexcept>

namespace amb::control {

Eigen::MatrixXd discrete_closed_loop(const numerics::StateSpace& P, const numerics::StateSpace& K, int L) {
  if (!P.is_discrete() || !K.is_discrete())
    throw std::invalid_argument("discrete_closed_loop: both systems must be discrete");
  if (std::abs(P.Ts - K.Ts) > 1e-12 * P.Ts)
    throw std::invalid_argument("discrete_closed_loop: sample times differ");
  if (K.inputs() != P.outputs() || K.outputs() != P.inputs()) {
    throw std::invalid_argument("discrete_closed_loop: controller is " + std::to_string(K.outputs()) + "x" +
                                std::to_string(K.inputs()) + ", plant is " + std::to_string(P.outputs()) +
                                "x" + std::to_string(P.inputs()));
  }
  if (L < 0) throw std::invalid_argument("discrete_closed_loop: negative delay");
  if (P.D.size() > 0 && P.D.cwiseAbs().maxCoeff() > 0) {
    throw std::invalid_argument("discrete_closed_loop: the plant must be strictly proper (D = 0)");
  }
  const int n = P.states(), nc = K.states(), m = P.inputs();
  const int nb = L * m, N = n + nc + nb;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N, N);
  const Eigen::MatrixXd DcC = K.D * P.C;  // m x n
  if (L == 0) {
    A.block(0, 0, n, n) = P.A + P.B * DcC;
    A.block(0, n, n, nc) = P.B * K.C;
  } else {
    A.block(0, 0, n, n) = P.A;
    A.block(0, n + nc, n, m) = P.B;
  }
  A.block(n, 0, nc, n) = K.B * P.C;
  A.block(n, n, nc, nc) = K.A;
  if (L > 0) {
    for (int i = 0; i + 1 < L; ++i) A.block(n + nc + i * m, n + nc + (i + 1) * m, m, m).setIdentity();
    A.block(n + nc + (L - 1) * m, 0, m, n) = DcC;
    A.block(n + nc + (L - 1) * m, n, m, nc) = K.C;
  }
  return A;
}

double closed_loop_spectral_radius(const numerics::StateSpace& P, const numerics::StateSpace& K, int L) {
  return numerics::spectral_radius(discrete_closed_loop(P, K, L));
}

}  // namespace amb::control
