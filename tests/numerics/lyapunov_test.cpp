#include "core/numerics/lyapunov.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;
using testing::is_symmetric;
using testing::min_eig;
using testing::rel_diff;

MatrixXd test_q() {
  MatrixXd Q(3, 3);
  Q << 2, 1, 0, 1, 3, 0.5, 0, 0.5, 1;
  return Q;
}

TEST(ContinuousLyapunov, GoldenScipyAndResidual) {
  MatrixXd A(3, 3);
  A << -1, 2, 0, 0, -3, 1, 0.5, 0, -2;
  const MatrixXd Q = test_q();
  const MatrixXd X = solve_continuous_lyapunov(A, Q);
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; print(sl.solve_continuous_lyapunov(
  //   np.array([[-1.,2,0],[0,-3,1],[0.5,0,-2]]), -np.array([[2.,1,0],[1,3,0.5],[0,0.5,1]])))"
  MatrixXd X_scipy(3, 3);
  X_scipy << 2.3606557377049193, 0.6803278688524591, 0.5573770491803285,  //
      0.6803278688524591, 0.5819672131147542, 0.24590163934426254,        //
      0.5573770491803284, 0.24590163934426257, 0.3893442622950823;
  EXPECT_LT(rel_diff(X, X_scipy), 1e-9);
  EXPECT_LT((A * X + X * A.transpose() + Q).norm() / X.norm(), 1e-12);
  EXPECT_TRUE(is_symmetric(X));
  EXPECT_GT(min_eig(X), 0.0);  // A Hurwitz, Q > 0
}

TEST(DiscreteLyapunov, GoldenScipyAndResidual) {
  MatrixXd A(3, 3);
  A << 0.5, 0.2, 0, 0, -0.4, 0.1, 0.3, 0, 0.6;
  const MatrixXd Q = test_q();
  const MatrixXd X = solve_discrete_lyapunov(A, Q);
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; print(sl.solve_discrete_lyapunov(
  //   np.array([[0.5,0.2,0],[0,-0.4,0.1],[0.3,0,0.6]]), np.array([[2.,1,0],[1,3,0.5],[0,0.5,1]])))"
  MatrixXd X_scipy(3, 3);
  X_scipy << 3.0261298808507546, 0.6370238186884649, 0.7850241686103442,  //
      0.6370238186884649, 3.554816172509325, 0.47813338981933223,         //
      0.7850241686103442, 0.47813338981933223, 2.4296256093379562;
  EXPECT_LT(rel_diff(X, X_scipy), 1e-9);
  EXPECT_LT((A * X * A.transpose() - X + Q).norm() / X.norm(), 1e-12);
  EXPECT_TRUE(is_symmetric(X));
  EXPECT_GT(min_eig(X), 0.0);
}

TEST(ContinuousLyapunov, SingularEquationThrowsNamingSb03md) {
  // Eigenvalues +1 and -1: lambda_i + lambda_j = 0, no unique solution.
  MatrixXd A(2, 2);
  A << 1, 0, 0, -1;
  expect_throw_with<std::runtime_error>([&] { solve_continuous_lyapunov(A, MatrixXd::Identity(2, 2)); },
                                        "SB03MD failed with INFO = 3");
}

TEST(ContinuousLyapunov, DimensionMismatchThrows) {
  expect_throw_with<std::invalid_argument>(
      [] { solve_continuous_lyapunov(-MatrixXd::Identity(3, 3), MatrixXd::Identity(2, 2)); }, "Q is 2x2");
  expect_throw_with<std::invalid_argument>(
      [] { solve_discrete_lyapunov(MatrixXd::Identity(2, 3), MatrixXd::Identity(2, 2)); }, "A is 2x3");
}

}  // namespace
}  // namespace amb::numerics
