// The conditions (4.9) of Theorem 4.1.1 and the linearisation behind (5.1c).
#include "core/tpf/tpf_conditions.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace amb::tpf {
namespace {

using Eigen::MatrixXd;

MatrixXd scalar(double v) { return MatrixXd::Constant(1, 1, v); }

TEST(TpfDelayTerm, MatchesAnIndependentValue) {
  // /usr/bin/python3 -c "import numpy as np; a,w,D=1000.,1000.,6e-6;
  //   print(repr(a**3*D/w*(np.exp(2*w*D)-np.exp(w*D))))"  ->  0.0363255168720773
  EXPECT_NEAR(tpf_delay_term(1000.0, 1000.0, 6e-6), 0.0363255168720773, 1e-15);
  EXPECT_EQ(tpf_delay_term(1000.0, 1000.0, 0.0), 0.0);
}

TEST(TpfDelayTerm, DerivativesMatchFiniteDifferences) {
  const double alpha = 652.58, omega = 638.74, D = 2.02e-4;  // the dissertation's rotor solution (5.1.2)
  const DelayTermLinearisation lin = linearise_tpf_delay_term(alpha, omega, D);
  EXPECT_DOUBLE_EQ(lin.f, tpf_delay_term(alpha, omega, D));
  const auto central = [](auto f, double x) {
    const double h = 1e-6 * x;
    return (f(x + h) - f(x - h)) / (2.0 * h);
  };
  const double fa = central([&](double a) { return tpf_delay_term(a, omega, D); }, alpha);
  const double fw = central([&](double w) { return tpf_delay_term(alpha, w, D); }, omega);
  const double fd = central([&](double d) { return tpf_delay_term(alpha, omega, d); }, D);
  EXPECT_NEAR(lin.df_dalpha, fa, 1e-6 * std::abs(fa));
  EXPECT_NEAR(lin.df_domega, fw, 1e-6 * std::abs(fw));
  EXPECT_NEAR(lin.df_ddelay, fd, 1e-6 * std::abs(fd));
  // The coefficient printed in (5.1c) for d_omega, alpha^3 D / omega (h2 - h1), is not this derivative.
  const double e = std::exp(omega * D);
  const double printed = alpha * alpha * alpha * D / omega * ((2 * e * e - e) - (e * e - e));
  EXPECT_GT(std::abs(printed - fw), 0.5 * std::abs(fw));
}

// Scalar plant dx/dt = x + u (A = 1, B = 1) with alpha = omega = 4 and W = 0.3:
//   (4.9a) 4 * 0.3 - 1 = 0.2 >= 0,  (4.9b) 2 (1 - 2) 0.3 = -0.6 < 0,
//   (4.9c) 2 (1 + c) 0.3 < 1  <=>  2c < 2/3 (holds at D = 0.05: 2c = 0.2163, fails at D = 0.2).
TEST(VerifyTpfConditions, ScalarCaseByHand) {
  const MatrixXd A = scalar(1.0), B = scalar(1.0), W = scalar(0.3);
  double margin = 0.0;
  EXPECT_TRUE(verify_tpf_conditions(A, B, W, 4.0, 4.0, 0.05, &margin));
  EXPECT_GT(margin, 0.0);
  const TpfConditionMargins m = tpf_condition_margins(A, B, W, 4.0, 4.0, 0.05);
  EXPECT_NEAR(m.a, 0.2 / (1.2 + 1.0), 1e-12);
  EXPECT_NEAR(m.b, (1.2 - 0.6) / (1.2 + 0.6), 1e-12);
  const double f = 0.2163375515848804;  // 2c at D = 0.05, by the python3 line above with a, w, D = 4, 4, 0.05
  EXPECT_NEAR(m.c, (1.0 - 0.6 - 0.3 * f) / (1.0 + 0.6 + 0.3 * f), 1e-12);
  EXPECT_DOUBLE_EQ(margin, m.min());

  EXPECT_FALSE(verify_tpf_conditions(A, B, W, 4.0, 4.0, 0.2, &margin));
  EXPECT_LT(margin, 0.0);
  EXPECT_FALSE(verify_tpf_conditions(A, B, scalar(0.2), 4.0, 4.0, 0.05));  // (4.9a): 0.8 < 1
  EXPECT_FALSE(verify_tpf_conditions(A, B, W, 4.0, 1.5, 0.05));            // (4.9b): omega / 2 < 1
  EXPECT_FALSE(verify_tpf_conditions(A, B, W, -4.0, 4.0, 0.05));
  EXPECT_FALSE(verify_tpf_conditions(A, B, W, 4.0, 0.0, 0.05));
}

TEST(VerifyTpfConditions, RejectsMismatchedShapes) {
  const MatrixXd A = MatrixXd::Identity(2, 2);
  EXPECT_THROW(verify_tpf_conditions(A, MatrixXd::Ones(3, 1), A, 1, 1, 0), std::invalid_argument);
  EXPECT_THROW(verify_tpf_conditions(A, MatrixXd::Ones(2, 1), MatrixXd::Identity(3, 3), 1, 1, 0),
               std::invalid_argument);
  EXPECT_THROW(verify_tpf_conditions(MatrixXd::Ones(2, 3), MatrixXd::Ones(2, 1), A, 1, 1, 0),
               std::invalid_argument);
  MatrixXd nan = A;
  nan(0, 1) = std::nan("");
  EXPECT_THROW(verify_tpf_conditions(nan, MatrixXd::Ones(2, 1), A, 1, 1, 0), std::invalid_argument);
}

TEST(TpfGain, IsMinusBTransposeWInverse) {
  MatrixXd W(2, 2), B(2, 1);
  W << 2.0, 0.5, 0.5, 1.0;
  B << 0.0, -3.0;
  const MatrixXd K = tpf_gain(B, W);
  EXPECT_LT((K * W + B.transpose()).norm(), 1e-14);
  EXPECT_THROW(tpf_gain(B, -W), std::invalid_argument);
}

}  // namespace
}  // namespace amb::tpf
