// The SDPA wrapper on problems with known optima.
#include "core/tpf/sdp.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace amb::tpf {
namespace {

using Eigen::MatrixXd;

// min t subject to t I - M >= 0 has the optimum lambda_max(M).
TEST(LmiProblem, MinimisesTheLargestEigenvalue) {
  MatrixXd M(3, 3);
  M << 2.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 4.0;
  LmiProblem problem;
  const ScalarVar t = problem.add_scalar();
  SymmetricAffine lmi(3, "tI - M");
  lmi.add_constant(-M).add_scalar(t, MatrixXd::Identity(3, 3));
  problem.add_lmi(lmi);
  problem.set_objective(t, 1.0);
  const SdpResult r = problem.solve();
  ASSERT_EQ(r.status, SdpStatus::kOptimal) << r.phase;
  // Golden value: numpy.linalg.eigvalsh([[2,1,0],[1,3,1],[0,1,4]]).max() = 3 + sqrt(3).
  EXPECT_NEAR(r.value(t), 3.0 + std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(r.primal_objective, 3.0 + std::sqrt(3.0), 1e-6);
  EXPECT_GT(r.lmi_min_eigenvalues[0], -1e-7);
}

// A matrix variable: min trace-free problem "min t s.t. t I >= X >= M" gives X = M's projection... use
// the Lyapunov LMI instead: find P with A'P + PA <= -I, P >= I for a Hurwitz A, then minimise the
// largest eigenvalue of P; the optimum is at most lambda_max of the Lyapunov solution.
TEST(LmiProblem, SolvesALyapunovLmiWithAMatrixVariable) {
  MatrixXd A(2, 2);
  A << 0.0, 1.0, -2.0, -3.0;
  const MatrixXd I = MatrixXd::Identity(2, 2);
  LmiProblem problem;
  const SymmetricVar P = problem.add_symmetric(2);
  const ScalarVar t = problem.add_scalar();
  SymmetricAffine lyap(2, "-(A'P + PA) - I");
  lyap.add_constant(-I).add_congruence(P, -A.transpose(), I);
  problem.add_lmi(lyap);
  SymmetricAffine lower(2, "P - I");
  lower.add_constant(-I).add_matrix(P);
  problem.add_lmi(lower);
  SymmetricAffine upper(2, "tI - P");
  upper.add_scalar(t, I).add_matrix(P, -1.0);
  problem.add_lmi(upper);
  problem.set_objective(t, 1.0);
  const SdpResult r = problem.solve();
  ASSERT_EQ(r.status, SdpStatus::kOptimal) << r.phase << r.messages;
  const MatrixXd& Pv = r.value(P);
  EXPECT_LT((Pv - Pv.transpose()).norm(), 1e-12);
  const MatrixXd Q = A.transpose() * Pv + Pv * A;
  EXPECT_LT(Eigen::SelfAdjointEigenSolver<MatrixXd>(Q + I).eigenvalues().maxCoeff(), 1e-6);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatrixXd>(Pv - I).eigenvalues().minCoeff(), -1e-6);
  EXPECT_NEAR(r.value(t), Eigen::SelfAdjointEigenSolver<MatrixXd>(Pv).eigenvalues().maxCoeff(), 1e-5);
}

// x >= 1 and x <= -1 (as 1x1 LMIs) cannot both hold.
TEST(LmiProblem, ReportsInfeasibility) {
  LmiProblem problem;
  const ScalarVar x = problem.add_scalar();
  const MatrixXd one = MatrixXd::Identity(1, 1);
  SymmetricAffine ge(1, "x - 1");
  ge.add_constant(-one).add_scalar(x, one);
  SymmetricAffine le(1, "-1 - x");
  le.add_constant(-one).add_scalar(x, -one);
  problem.add_lmi(ge);
  problem.add_lmi(le);
  problem.set_objective(x, 1.0);
  EXPECT_EQ(problem.solve().status, SdpStatus::kInfeasible);
}

TEST(LmiProblem, ReportsAnUnboundedObjective) {
  LmiProblem problem;
  const ScalarVar x = problem.add_scalar();
  const MatrixXd one = MatrixXd::Identity(1, 1);
  SymmetricAffine ge(1, "-x");  // x <= 0, minimise x
  ge.add_scalar(x, -one);
  problem.add_lmi(ge);
  problem.set_objective(x, 1.0);
  EXPECT_EQ(problem.solve().status, SdpStatus::kUnbounded);
}

TEST(SymmetricAffine, RejectsMalformedTerms) {
  LmiProblem problem;
  const SymmetricVar X = problem.add_symmetric(2);
  SymmetricAffine F(3, "F");
  EXPECT_THROW(F.add_constant(MatrixXd::Identity(2, 2)), std::invalid_argument);
  MatrixXd nonsym(3, 3);
  nonsym << 1, 2, 3, 0, 1, 0, 0, 0, 1;
  EXPECT_THROW(F.add_constant(nonsym), std::invalid_argument);
  MatrixXd nan = MatrixXd::Identity(3, 3);
  nan(1, 1) = std::nan("");
  EXPECT_THROW(F.add_constant(nan), std::invalid_argument);
  EXPECT_THROW(F.add_congruence(X, MatrixXd::Identity(3, 3), MatrixXd::Identity(3, 3)),
               std::invalid_argument);
  EXPECT_THROW(F.add_matrix(X), std::invalid_argument);
  // A variable that appears nowhere makes SDPA's Schur complement singular: refused up front.
  const ScalarVar unused = problem.add_scalar();
  (void)unused;
  SymmetricAffine G(2, "G");
  G.add_matrix(X).add_constant(-MatrixXd::Identity(2, 2));
  problem.add_lmi(G);
  try {
    problem.solve();
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("appears in no LMI"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace amb::tpf
