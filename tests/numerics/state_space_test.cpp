#include "core/numerics/state_space.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;

StateSpace first_order(double pole, double gain) {
  StateSpace s;
  s.A = MatrixXd::Constant(1, 1, -pole);
  s.B = MatrixXd::Constant(1, 1, pole * gain);
  s.C = MatrixXd::Ones(1, 1);
  s.D = MatrixXd::Zero(1, 1);
  return s;
}

TEST(StateSpace, ValidateNamesTheBadMatrix) {
  StateSpace s;
  s.A = MatrixXd::Identity(4, 4);
  s.B = MatrixXd::Zero(3, 2);
  s.C = MatrixXd::Zero(1, 4);
  s.D = MatrixXd::Zero(1, 2);
  expect_throw_with<std::invalid_argument>([&] { s.validate(); },
                                           "B is 3x2, expected 4 rows to match A (4x4)");
  s.B = MatrixXd::Zero(4, 2);
  s.validate();
  EXPECT_EQ(s.states(), 4);
  EXPECT_EQ(s.inputs(), 2);
  EXPECT_EQ(s.outputs(), 1);
  s.input_names = {"only_one"};
  expect_throw_with<std::invalid_argument>([&] { s.validate(); }, "input_names has 1 entries, expected 2");
  s.input_names.clear();
  s.Ts = -1;
  expect_throw_with<std::invalid_argument>([&] { s.validate(); }, "Ts = -1");
  s.Ts = 0;
  s.A(0, 0) = std::numeric_limits<double>::quiet_NaN();
  expect_throw_with<std::invalid_argument>([&] { s.validate(); }, "A has non-finite");
}

TEST(Stability, HurwitzSchurAndSpectralMeasures) {
  MatrixXd A(2, 2);
  A << 0, 1, -2, -3;  // eigenvalues -1, -2
  EXPECT_NEAR(spectral_abscissa(A), -1.0, 1e-12);
  EXPECT_NEAR(spectral_radius(A), 2.0, 1e-12);
  EXPECT_TRUE(is_hurwitz(A));
  EXPECT_FALSE(is_schur(A));
  MatrixXd R(2, 2);
  R << 0, -0.5, 0.5, 0;  // eigenvalues +-0.5j
  EXPECT_TRUE(is_schur(R));
  EXPECT_FALSE(is_hurwitz(R));  // on the imaginary axis
  expect_throw_with<std::invalid_argument>([] { is_hurwitz(MatrixXd::Ones(2, 3)); }, "A is 2x3");
}

TEST(StateSpace, SeriesMultipliesDcGains) {
  const StateSpace s = series(first_order(2.0, 3.0), first_order(5.0, 0.5));
  EXPECT_EQ(s.states(), 2);
  EXPECT_NEAR(dc_gain(s)(0, 0), 1.5, 1e-12);
}

TEST(StateSpace, FeedbackStatic) {
  const StateSpace cl = feedback_static(first_order(1.0, 1.0), MatrixXd::Constant(1, 1, 3.0));
  EXPECT_NEAR(cl.A(0, 0), -4.0, 1e-15);
  EXPECT_NEAR(dc_gain(cl)(0, 0), 0.25, 1e-12);
}

TEST(StateSpace, DcGainDiscrete) {
  StateSpace s = first_order(1.0, 1.0);
  s.A(0, 0) = 0.5;
  s.B(0, 0) = 1.0;
  s.Ts = 0.1;
  EXPECT_NEAR(dc_gain(s)(0, 0), 2.0, 1e-12);  // 1 / (1 - 0.5)
}

}  // namespace
}  // namespace amb::numerics
