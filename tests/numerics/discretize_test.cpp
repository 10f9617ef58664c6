#include "core/numerics/discretize.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;
using testing::rel_diff;

TEST(Expm, GoldenScipy) {
  MatrixXd A(2, 2);
  A << 0, 1, -2, -3;
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; print(sl.expm(np.array([[0.,1],[-2,-3]])))"
  // (also by hand: eigenvalues -1, -2, e^A = [[2e^-1 - e^-2, e^-1 - e^-2], [-2e^-1 + 2e^-2, -e^-1 + 2e^-2]])
  MatrixXd E_scipy(2, 2);
  E_scipy << 0.6004235991062719, 0.23254415793482963, -0.46508831586965926, -0.09720887469821694;
  EXPECT_LT(rel_diff(expm(A), E_scipy), 1e-12);
}

TEST(C2dZoh, DoubleIntegratorClosedForm) {
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const double Ts = 0.01;
  const Discretized d = c2d_zoh(A, B, Ts);
  MatrixXd Ad(2, 2), Bd(2, 1);
  Ad << 1, Ts, 0, 1;
  Bd << Ts * Ts / 2, Ts;
  EXPECT_LT(rel_diff(d.Ad, Ad), 1e-14);
  EXPECT_LT(rel_diff(d.Bd, Bd), 1e-14);
}

TEST(C2dZoh, GoldenScipyDampedOscillator) {
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, -4, -0.4;
  B << 0, 1;
  const Discretized d = c2d_zoh(A, B, 0.05);
  // /usr/bin/python3 -c "import numpy as np, scipy.signal as ss; print(ss.cont2discrete((np.array(
  //   [[0.,1],[-4,-0.4]]), np.array([[0.],[1]]), np.eye(2), np.zeros((2,1))), 0.05, method='zoh')[:2])"
  MatrixXd Ad(2, 2), Bd(2, 1);
  Ad << 0.9950372994536869, 0.04942085299780529, -0.1976834119912212, 0.9752689582545647;
  Bd << 0.00124067513657828, 0.04942085299780529;
  EXPECT_LT(rel_diff(d.Ad, Ad), 1e-12);
  EXPECT_LT(rel_diff(d.Bd, Bd), 1e-12);
}

TEST(C2dZoh, StateSpaceKeepsCAndNames) {
  StateSpace s;
  s.A = -MatrixXd::Identity(1, 1);
  s.B = MatrixXd::Ones(1, 1);
  s.C = 2 * MatrixXd::Ones(1, 1);
  s.D = MatrixXd::Zero(1, 1);
  s.input_names = {"i_A"};
  const StateSpace d = c2d_zoh(s, 0.1);
  EXPECT_EQ(d.Ts, 0.1);
  EXPECT_EQ(d.C(0, 0), 2.0);
  EXPECT_EQ(d.input_names, s.input_names);
  EXPECT_NEAR(d.A(0, 0), std::exp(-0.1), 1e-15);
  EXPECT_NEAR(d.B(0, 0), 1 - std::exp(-0.1), 1e-15);
  expect_throw_with<std::invalid_argument>([&] { c2d_zoh(d, 0.1); }, "already discrete");
}

TEST(C2dZoh, BadInputThrows) {
  expect_throw_with<std::invalid_argument>(
      [] { c2d_zoh(MatrixXd::Identity(2, 2), MatrixXd::Ones(3, 1), 0.1); }, "B is 3x1");
  expect_throw_with<std::invalid_argument>(
      [] { c2d_zoh(MatrixXd::Identity(2, 2), MatrixXd::Ones(2, 1), 0.0); }, "Ts = 0");
  expect_throw_with<std::invalid_argument>([] { expm(MatrixXd::Ones(2, 3)); }, "A is 2x3");
}

}  // namespace
}  // namespace amb::numerics
