#include "core/numerics/sylvester.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;
using testing::rel_diff;

TEST(Sylvester, GoldenScipyAndResidual) {
  MatrixXd A(2, 2), B(3, 3), C(2, 3);
  A << 1, 2, 3, 4;
  B << 5, 0, 1, 1, 6, 0, 0, 1, 7;
  C << 1, 2, 3, 4, 5, 6;
  const MatrixXd X = solve_sylvester(A, B, C);
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; print(sl.solve_sylvester(
  //   np.array([[1.,2],[3,4]]), np.array([[5.,0,1],[1,6,0],[0,1,7]]), np.array([[1.,2,3],[4,5,6]])))"
  MatrixXd X_scipy(2, 3);
  X_scipy << 0.01410050604053844, 0.1287109968170326, 0.2637997609816318,  //
      0.39334298346986807, 0.4176116306495697, 0.43775070305320324;
  EXPECT_LT(rel_diff(X, X_scipy), 1e-9);
  EXPECT_LT((A * X + X * B - C).norm() / C.norm(), 1e-12);
}

TEST(Sylvester, RegulatorEquationForm) {
  // Output-regulator form X S = A X + B U + P  <=>  (-A) X + X S = B U + P, here with a harmonic
  // exosystem S (rotor unbalance at 100 rad/s) and U = 0.
  MatrixXd A(2, 2), S(2, 2), P(2, 2);
  A << 0, 1, -4, -0.4;
  S << 0, 100, -100, 0;
  P << 1, 0, 0, 1;
  const MatrixXd X = solve_sylvester(-A, S, P);
  EXPECT_LT((X * S - A * X - P).norm() / P.norm(), 1e-12);
}

TEST(DiscreteSylvester, Residual) {
  MatrixXd A(2, 2), B(2, 2), C(2, 2);
  A << 0.5, 0.1, 0, 0.3;
  B << 0.2, 0, 0.4, -0.6;
  C << 1, 2, 3, 4;
  const MatrixXd X = solve_discrete_sylvester(A, B, C);
  EXPECT_LT((X + A * X * B - C).norm() / C.norm(), 1e-12);
}

TEST(Sylvester, SingularThrowsNamingSb04md) {
  // lambda(A) = 1 and mu(B) = -1: A X + X B = C is singular.
  const MatrixXd A = MatrixXd::Identity(1, 1), B = -MatrixXd::Identity(1, 1);
  expect_throw_with<std::runtime_error>([&] { solve_sylvester(A, B, MatrixXd::Ones(1, 1)); }, "SB04MD");
}

TEST(Sylvester, DimensionMismatchThrows) {
  expect_throw_with<std::invalid_argument>(
      [] { solve_sylvester(MatrixXd::Identity(2, 2), MatrixXd::Identity(3, 3), MatrixXd::Ones(3, 2)); },
      "C is 3x2");
}

}  // namespace
}  // namespace amb::numerics
