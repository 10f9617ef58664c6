#include "core/numerics/model_reduction.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>

#include "core/numerics/discretize.hpp"
#include "core/numerics/lyapunov.hpp"
#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using testing::expect_throw_with;

/// Two slow modes that dominate and two fast, weakly coupled ones: a clear gap after sigma_2.
StateSpace gapped_system() {
  StateSpace s;
  s.A = Eigen::Vector4d(-1, -2, -50, -80).asDiagonal();
  s.B = MatrixXd::Ones(4, 1);
  s.C.resize(1, 4);
  s.C << 1, 2, 0.05, 0.02;
  s.D = MatrixXd::Zero(1, 1);
  s.input_names = {"u"};
  s.output_names = {"y"};
  return s;
}

/// sigma_i = sqrt(lambda_i(Wc Wo)) from the two gramians, sorted descending.
VectorXd gramian_hsv(const StateSpace& s) {
  MatrixXd Wc, Wo;
  if (s.is_discrete()) {
    Wc = solve_discrete_lyapunov(s.A, s.B * s.B.transpose());
    Wo = solve_discrete_lyapunov(s.A.transpose(), s.C.transpose() * s.C);
  } else {
    Wc = solve_continuous_lyapunov(s.A, s.B * s.B.transpose());
    Wo = solve_continuous_lyapunov(s.A.transpose(), s.C.transpose() * s.C);
  }
  VectorXd ev = Eigen::EigenSolver<MatrixXd>(Wc * Wo).eigenvalues().real();
  for (Eigen::Index i = 0; i < ev.size(); ++i) ev(i) = std::sqrt(std::max(0.0, ev(i)));
  std::sort(ev.begin(), ev.end(), std::greater<double>());
  return ev;
}

TEST(HankelSingularValues, GoldenScipySortedAndMatchesGramians) {
  const StateSpace s = gapped_system();
  const VectorXd hsv = hankel_singular_values(s);
  ASSERT_EQ(hsv.size(), 4);
  EXPECT_TRUE(std::is_sorted(hsv.begin(), hsv.end(), std::greater<double>()));
  // /usr/bin/python3 -c "import numpy as np, scipy.linalg as sl; A=np.diag([-1.,-2,-50,-80]);
  // B=np.ones((4,1));
  //   C=np.array([[1.,2,0.05,0.02]]); P=sl.solve_continuous_lyapunov(A,-B@B.T);
  //   Q=sl.solve_continuous_lyapunov(A.T,-C.T@C); print(np.sort(np.sqrt(np.linalg.eigvals(P@Q).real))[::-1])"
  const Eigen::Vector4d scipy(9.714699508762490e-01, 2.865524755039289e-02, 4.952617575627886e-04,
                              4.539815793025761e-06);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(hsv(i), scipy(i), 1e-9 * scipy(0)) << "i = " << i;
  const VectorXd g = gramian_hsv(s);
  EXPECT_LT((hsv - g).norm() / g.norm(), 1e-9);
}

TEST(HankelSingularValues, DiscreteMatchesGramians) {
  const StateSpace d = c2d_zoh(gapped_system(), 0.01);
  const VectorXd hsv = hankel_singular_values(d);
  EXPECT_TRUE(std::is_sorted(hsv.begin(), hsv.end(), std::greater<double>()));
  const VectorXd g = gramian_hsv(d);
  EXPECT_LT((hsv - g).norm() / g.norm(), 1e-8);
}

TEST(BalancedTruncation, KeepsDcGainWithinBoundAndDominantHsv) {
  const StateSpace s = gapped_system();
  const VectorXd hsv = hankel_singular_values(s);
  const StateSpace r = balanced_truncation(s, 2);
  ASSERT_EQ(r.states(), 2);
  EXPECT_TRUE(is_hurwitz(r.A));
  EXPECT_EQ(r.input_names, s.input_names);
  // |G(0) - Gr(0)| <= ||G - Gr||_inf <= 2 (sigma_3 + sigma_4).
  const double bound = 2.0 * (hsv(2) + hsv(3));
  const double dc = dc_gain(s)(0, 0), dc_r = dc_gain(r)(0, 0);
  EXPECT_NEAR(dc, 1.0 + 1.0 + 0.05 / 50 + 0.02 / 80, 1e-12);
  EXPECT_LE(std::abs(dc - dc_r), bound);
  EXPECT_LT(std::abs(dc - dc_r) / dc, 1e-3);
  // A balanced truncation keeps the retained Hankel singular values.
  const VectorXd hsv_r = hankel_singular_values(r);
  EXPECT_NEAR(hsv_r(0), hsv(0), 1e-9);
  EXPECT_NEAR(hsv_r(1), hsv(1), 1e-9);
}

TEST(BalancedTruncation, RejectsUnstableAndBadOrder) {
  StateSpace s = gapped_system();
  expect_throw_with<std::invalid_argument>([&] { balanced_truncation(s, 5); }, "order = 5");
  s.A(0, 0) = 0.5;
  expect_throw_with<std::invalid_argument>([&] { balanced_truncation(s, 2); }, "not Hurwitz");
  expect_throw_with<std::invalid_argument>([&] { hankel_singular_values(s); }, "not Hurwitz");
}

}  // namespace
}  // namespace amb::numerics
