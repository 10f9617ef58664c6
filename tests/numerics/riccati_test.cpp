#include "core/numerics/riccati.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "core/numerics/state_space.hpp"
#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;
using testing::is_symmetric;
using testing::min_eig;
using testing::rel_diff;

MatrixXd care_residual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                       const MatrixXd& X) {
  return A.transpose() * X + X * A - X * B * R.inverse() * B.transpose() * X + Q;
}

MatrixXd dare_residual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                       const MatrixXd& X) {
  const MatrixXd S = R + B.transpose() * X * B;
  return A.transpose() * X * A - X - A.transpose() * X * B * S.inverse() * B.transpose() * X * A + Q;
}

TEST(SolveCare, DoubleIntegratorClosedForm) {
  // x'' = u, Q = I, R = 1: X = [[sqrt3, 1], [1, sqrt3]], K = [1, sqrt3] (by hand from the 3 scalar
  // equations).
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const RiccatiResult r = solve_care(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  MatrixXd X(2, 2), K(1, 2);
  X << std::sqrt(3.0), 1, 1, std::sqrt(3.0);
  K << 1, std::sqrt(3.0);
  EXPECT_LT(rel_diff(r.X, X), 1e-12);
  EXPECT_LT(rel_diff(r.K, K), 1e-12);
  EXPECT_LT(r.residual, 1e-12);
}

TEST(SolveCare, GoldenScipyUnstableMimo) {
  MatrixXd A(3, 3), B(3, 2), R(2, 2);
  A << 1, 2, 0, 0, -1, 1, 1, 0, -2;
  B << 1, 0, 0, 1, 1, 1;
  const MatrixXd Q = Eigen::Vector3d(1, 2, 3).asDiagonal();
  R << 2, 0.5, 0.5, 1;
  const RiccatiResult r = solve_care(A, B, Q, R);
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; A=np.array([[1.,2,0],[0,-1,1],[1,0,-2]]);
  //   B=np.array([[1.,0],[0,1],[1,1]]); print(sl.solve_continuous_are(A,B,np.diag([1.,2,3]),
  //   np.array([[2,.5],[.5,1]])))"   (SciPy 1.10.1)
  MatrixXd X_scipy(3, 3);
  X_scipy << 3.021472183059524, 1.9625058822979837, 0.24145940335822813,  //
      1.9625058822979837, 2.0931208108401047, 0.1640205714108628,         //
      0.24145940335822813, 0.1640205714108628, 0.6383396489396769;
  EXPECT_LT(rel_diff(r.X, X_scipy), 1e-9);
  EXPECT_TRUE(is_symmetric(r.X));
  EXPECT_GE(min_eig(r.X), 0.0);
  const MatrixXd res = care_residual(A, B, Q, R, r.X);
  EXPECT_LT(res.norm() / r.X.norm(), 1e-9);
  EXPECT_LT(r.residual, 1e-9);
  EXPECT_LT(rel_diff(r.K, R.inverse() * B.transpose() * r.X), 1e-12);
  EXPECT_TRUE(is_hurwitz(A - B * r.K));
}

TEST(SolveDare, GoldenScipyDiscreteDoubleIntegrator) {
  MatrixXd A(2, 2), B(2, 1), R(1, 1);
  A << 1, 0.1, 0, 1;
  B << 0.005, 0.1;
  const MatrixXd Q = Eigen::Vector2d(1, 0.1).asDiagonal();
  R << 0.01;
  const RiccatiResult r = solve_dare(A, B, Q, R);
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; print(sl.solve_discrete_are(
  //   np.array([[1,0.1],[0,1.]]), np.array([[0.005],[0.1]]), np.diag([1,0.1]), np.array([[0.01]])))"
  MatrixXd X_scipy(2, 2);
  X_scipy << 6.022540785844548, 1.0124228365658334, 1.0124228365658334, 0.6091146407455241;
  EXPECT_LT(rel_diff(r.X, X_scipy), 1e-9);
  EXPECT_TRUE(is_symmetric(r.X));
  EXPECT_GT(min_eig(r.X), 0.0);
  EXPECT_LT(dare_residual(A, B, Q, R, r.X).norm() / r.X.norm(), 1e-9);
  EXPECT_LT(r.residual, 1e-9);
  const MatrixXd K = (R + B.transpose() * r.X * B).inverse() * B.transpose() * r.X * A;
  EXPECT_LT(rel_diff(r.K, K), 1e-12);
  EXPECT_TRUE(is_schur(A - B * r.K));
}

TEST(Lqr, MatchesCareAndStabilizes) {
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 25, 0;  // unstable (inverted-pendulum-like, like an unsupported AMB axis)
  B << 0, 1;
  const LqrResult c = lqr(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1) * 0.1);
  EXPECT_TRUE(is_hurwitz(A - B * c.K));
  const RiccatiResult r = solve_care(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1) * 0.1);
  EXPECT_LT(rel_diff(c.S, r.X), 1e-15);
  const LqrResult d =
      dlqr(MatrixXd::Identity(2, 2) + 0.01 * A, 0.01 * B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_TRUE(is_schur(MatrixXd::Identity(2, 2) + 0.01 * A - 0.01 * B * d.K));
}

TEST(Dkalman, GoldenScipyAndFilterIdentities) {
  MatrixXd A(2, 2), G(2, 1), C(1, 2), Qn(1, 1), Rn(1, 1);
  A << 0.9, 0.2, -0.1, 0.8;
  G << 1, 0.5;
  C << 1, 0;
  Qn << 0.3;
  Rn << 0.2;
  const KalmanResult k = dkalman(A, G, C, Qn, Rn);
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; A=np.array([[0.9,0.2],[-0.1,0.8]]);
  //   G=np.array([[1.],[0.5]]); C=np.array([[1.,0]]); R=np.array([[0.2]]);
  //   P=sl.solve_discrete_are(A.T,C.T,G@np.array([[0.3]])@G.T,R); print(P, A@P@C.T@np.linalg.inv(C@P@C.T+R))"
  MatrixXd P_scipy(2, 2), L_scipy(2, 1);
  P_scipy << 0.43328682471133784, 0.18438703160183828, 0.18438703160183828, 0.09081197989145046;
  L_scipy << 0.6740003611398834, 0.16450830610256917;
  EXPECT_LT(rel_diff(k.P, P_scipy), 1e-9);
  EXPECT_LT(rel_diff(k.L, L_scipy), 1e-9);
  EXPECT_LT(rel_diff(k.L, A * k.M), 1e-14);
  EXPECT_TRUE(is_schur(A - k.L * C));
  EXPECT_TRUE(is_symmetric(k.P));
  EXPECT_GT(min_eig(k.P), 0.0);
}

TEST(SolveCare, DimensionMismatchThrowsInvalidArgument) {
  const MatrixXd A = MatrixXd::Identity(3, 3);
  expect_throw_with<std::invalid_argument>(
      [&] { solve_care(A, MatrixXd::Ones(2, 1), MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1)); },
      "B is 2x1");
  expect_throw_with<std::invalid_argument>(
      [&] { solve_dare(A, MatrixXd::Ones(3, 1), MatrixXd::Identity(3, 3), MatrixXd::Identity(2, 2)); },
      "R is 2x2");
  expect_throw_with<std::invalid_argument>(
      [&] {
        solve_care(MatrixXd::Ones(2, 3), MatrixXd::Ones(2, 1), MatrixXd::Identity(2, 2),
                   MatrixXd::Ones(1, 1));
      },
      "A is 2x3");
}

TEST(SolveCare, UnstabilizableThrowsRuntimeErrorNamingSb02od) {
  // The unstable mode 1 is not reachable from u.
  MatrixXd A(2, 2), B(2, 1);
  A << 1, 0, 0, -1;
  B << 0, 1;
  expect_throw_with<std::runtime_error>(
      [&] { solve_care(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1)); }, "SB02OD");
}

}  // namespace
}  // namespace amb::numerics
