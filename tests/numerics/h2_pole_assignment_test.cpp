// The unified gradient method (4.36)-(4.42) and the spectral split of Assumption 6.
#include "core/numerics/h2_pole_assignment.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "core/numerics/spectral_split.hpp"
#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;

MatrixXd random_matrix(long r, long c, std::mt19937& g) {
  std::normal_distribution<double> N(0.0, 1.0);
  MatrixXd M(r, c);
  for (long i = 0; i < r; ++i)
    for (long j = 0; j < c; ++j) M(i, j) = N(g);
  return M;
}

TEST(H2PoleAssignment, ScalarGoldenByHand) {
  // k = m = 1: the pole fixes K = -2a/l, and J1 = K^2 theta^2 / (2a) = 2 a theta^2 / l^2.
  MatrixXd G(1, 1), L(1, 1), T(1, 1), Lr(1, 1), U(1, 1);
  G << 3.0;
  L << 2.0;
  T << 0.5;
  Lr << -3.0;
  U << 1.0;
  const auto r = minimize_h2_pole_assignment(G, L, T, Lr, U);
  EXPECT_NEAR(r.K(0, 0), -3.0, 1e-12);
  EXPECT_NEAR(r.J1, 0.375, 1e-12);
  EXPECT_TRUE(r.converged);
}

TEST(H2PoleAssignment, GradientMatchesFiniteDifferences) {
  std::mt19937 g(7);
  const long k = 3, m = 2, s = 2;
  MatrixXd G = random_matrix(k, k, g);
  G.diagonal().array() += 3.0;  // anti-stable
  const MatrixXd L = random_matrix(k, m, g), T = random_matrix(k, s, g);
  const MatrixXd Lr = mirrored_poles(G, 0.5);
  const MatrixXd U = random_matrix(m, k, g);
  const auto at = evaluate_h2_pole_assignment(G, L, T, Lr, U);
  const double h = 1e-6;
  for (long i = 0; i < m; ++i) {
    for (long j = 0; j < k; ++j) {
      MatrixXd Up = U, Um = U;
      Up(i, j) += h;
      Um(i, j) -= h;
      const double fd = (evaluate_h2_pole_assignment(G, L, T, Lr, Up).J1 -
                         evaluate_h2_pole_assignment(G, L, T, Lr, Um).J1) /
                        (2 * h);
      EXPECT_NEAR(at.gradient_U(i, j), fd, 1e-5 * std::max(1.0, std::abs(fd))) << i << "," << j;
    }
  }
  // The closed loop has the assigned poles.
  const Eigen::VectorXcd cl = (G + L * at.K).eigenvalues(), want = Lr.eigenvalues();
  for (long i = 0; i < k; ++i) EXPECT_LT((want.array() - cl[i]).abs().minCoeff(), 1e-8);
}

TEST(H2PoleAssignment, DescentLowersJ1AndKeepsThePoles) {
  std::mt19937 g(11);
  const long k = 4, m = 2, s = 4;
  MatrixXd G = random_matrix(k, k, g);
  G.diagonal().array() += 2.0;
  const MatrixXd L = random_matrix(k, m, g), T = random_matrix(k, s, g);
  const MatrixXd Lr = mirrored_poles(G, 0.5);
  const auto r = minimize_h2_pole_assignment(G, L, T, Lr, MatrixXd::Ones(m, k));
  EXPECT_LT(r.J1, r.J1_start);
  EXPECT_GT(r.iterations, 0);
  const Eigen::VectorXcd cl = (G + L * r.K).eigenvalues();
  EXPECT_LT(cl.real().maxCoeff(), 0.0);
  // At the end the scale-free gradient is far below the start's: near a stationary point.
  const MatrixXd U0 = MatrixXd::Ones(m, k) / MatrixXd::Ones(m, k).norm();
  const auto start = evaluate_h2_pole_assignment(G, L, T, Lr, U0);
  EXPECT_LT(r.gradient, 1e-2 * start.gradient_U.norm() * U0.norm() / start.J1);
}

TEST(H2PoleAssignment, MirroredPolesKeepImaginaryPartsAndFloorTheDecay) {
  MatrixXd G(3, 3);
  G << 2.0, 5.0, 0.0, -5.0, 2.0, 0.0, 0.0, 0.0, 0.0;  // 2 +- 5i and 0
  const MatrixXd Lr = mirrored_poles(G, 0.7);
  const Eigen::VectorXcd ev = Lr.eigenvalues();
  int pairs = 0, real = 0;
  for (long i = 0; i < 3; ++i) {
    if (std::abs(ev[i].imag()) > 1e-12) {
      EXPECT_NEAR(ev[i].real(), -2.0, 1e-12);
      EXPECT_NEAR(std::abs(ev[i].imag()), 5.0, 1e-12);
      ++pairs;
    } else {
      EXPECT_NEAR(ev[i].real(), -0.7, 1e-12);
      ++real;
    }
  }
  EXPECT_EQ(pairs, 2);
  EXPECT_EQ(real, 1);
}

TEST(H2PoleAssignment, UncontrollablePairThrows) {
  MatrixXd G(2, 2), L(2, 1), T(2, 1);
  G << 1.0, 0.0, 0.0, 2.0;
  L << 1.0, 0.0;  // the mode at 2 is not reachable
  T << 1.0, 1.0;
  expect_throw_with<std::runtime_error>(
      [&] { minimize_h2_pole_assignment(G, L, T, mirrored_poles(G, 0.1), MatrixXd::Ones(1, 2)); },
      "not controllable");
}

TEST(SpectralSplit, BlockDiagonalWithTheAntiStablePartFirst) {
  std::mt19937 g(3);
  const MatrixXd D = (Eigen::VectorXd(5) << 2.0, -1.0, 0.5, -3.0, -0.2).finished().asDiagonal();
  const MatrixXd Q = random_matrix(5, 5, g);
  const MatrixXd A = Q * D * Q.inverse();
  const SpectralSplit s = split_spectrum(A, -1e-9);
  EXPECT_EQ(s.anti_stable, 2);
  EXPECT_GT(s.A_a.eigenvalues().real().minCoeff(), 0.0);
  EXPECT_LT(s.A_s.eigenvalues().real().maxCoeff(), 0.0);
  MatrixXd B = MatrixXd::Zero(5, 5);
  B.topLeftCorner(2, 2) = s.A_a;
  B.bottomRightCorner(3, 3) = s.A_s;
  EXPECT_LT((s.U * B * s.U_inv - A).norm() / A.norm(), 1e-10);
}

}  // namespace
}  // namespace amb::numerics
