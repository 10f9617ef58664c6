#include "core/numerics/regulator_equations.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "core/numerics/discretize.hpp"
#include "core/util/error.hpp"
#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;
using testing::rel_diff;

// A third-order plant in companion form (poles -1, -2, -3), a harmonic exosystem at 2 rad/s, a regulated
// output with a feedthrough D and an exosystem term Q.
struct SmallPlant {
  MatrixXd A{3, 3}, B{3, 1}, P{3, 2}, S{2, 2}, C{1, 3}, D{1, 1}, Q{1, 2};
  SmallPlant() {
    A << 0, 1, 0, 0, 0, 1, -6, -11, -6;
    B << 0, 0, 1;
    P << 1, 0, 0, 0, 0, 1;
    S << 0, -2, 2, 0;
    C << 1, 0, 0;
    D << 0.2;
    Q << 0.5, 0;
  }
};

TEST(RegulatorEquations, GoldenAgainstKroneckerSolve) {
  const SmallPlant p;
  const auto sol = solve_regulator_equations(p.A, p.B, p.P, p.S, p.C, p.D, p.Q);
  // An independent computation: the unknowns [vec Pi; vec Gam] of (4.13) as one Kronecker-product linear
  // system, solved by numpy (/usr/bin/python3 tests/numerics/golden/regulator_equations.py):
  //   top = [kron(S', I3) - kron(I2, A), -kron(I2, B)],  bottom = [kron(I2, C), kron(I2, D)]
  //   x = solve([top; bottom], [vec P; -vec Q])
  MatrixXd Pi(3, 2), Gam(1, 2);
  Pi << 0.26164383561643834, 0.5643835616438355,  //
      0.12876712328767131, -0.5232876712328768,   //
      -1.0465753424657536, -0.2575342465753423;
  Gam << -3.8082191780821915, -2.821917808219178;
  EXPECT_LT(rel_diff(sol.Pi, Pi), 1e-10);
  EXPECT_LT(rel_diff(sol.Gam, Gam), 1e-10);
  EXPECT_LT(sol.residual, 1e-13);
  EXPECT_GT(sol.conditioning, 1e-3);
}

TEST(RegulatorEquations, ResidualOfALargerSampledPlant) {
  // A lightly damped four-mass chain, two inputs, two regulated outputs, sampled at 1 kHz with the
  // exosystem of two harmonics (rotor unbalance at 100 rad/s and 2X): the discrete form of (4.13).
  const int n = 8, m = 2, s = 4;
  MatrixXd A = MatrixXd::Zero(n, n), B = MatrixXd::Zero(n, m), P = MatrixXd::Zero(n, s);
  A.topRightCorner(4, 4).setIdentity();
  for (int i = 0; i < 4; ++i) {
    A(4 + i, i) = -2e4;
    A(4 + i, 4 + i) = -2.0;
    if (i > 0) A(4 + i, i - 1) = 1e4;
    if (i < 3) A(4 + i, i + 1) = 1e4;
  }
  B(4, 0) = 1.0;
  B(7, 1) = 1.0;
  P(5, 0) = 1.0;
  P(6, 2) = 1.0;
  MatrixXd S = MatrixXd::Zero(s, s);
  S(0, 1) = -100.0;
  S(1, 0) = 100.0;
  S(2, 3) = -200.0;
  S(3, 2) = 200.0;
  MatrixXd Ac = MatrixXd::Zero(n + s, n + s), Bc = MatrixXd::Zero(n + s, m);
  Ac.topLeftCorner(n, n) = A;
  Ac.topRightCorner(n, s) = P;
  Ac.bottomRightCorner(s, s) = S;
  Bc.topRows(n) = B;
  const auto dz = c2d_zoh(Ac, Bc, 1e-3);
  const MatrixXd Phi = dz.Ad.topLeftCorner(n, n), Gamma = dz.Bd.topRows(n);
  const MatrixXd Pd = dz.Ad.topRightCorner(n, s), Sd = dz.Ad.bottomRightCorner(s, s);
  MatrixXd C = MatrixXd::Zero(m, n);
  C(0, 0) = 1.0;
  C(1, 3) = 1.0;
  const auto sol =
      solve_regulator_equations(Phi, Gamma, Pd, Sd, C, MatrixXd::Zero(m, m), MatrixXd::Zero(m, s));
  EXPECT_LT(sol.residual, 1e-10);
  EXPECT_LT((sol.Pi * Sd - Phi * sol.Pi - Gamma * sol.Gam - Pd).norm(), 1e-10 * Pd.norm());
  EXPECT_LT((C * sol.Pi).norm(), 1e-10 * sol.Pi.norm());
}

TEST(RegulatorEquations, TransmissionZeroAtTheExosystemFrequencyHasNoSolution) {
  // C (sI - A)^-1 B = (s^2 + 4) / ((s + 1)(s + 2)(s + 3)): zeros at +-2i, the exosystem's eigenvalues.
  SmallPlant p;
  p.C << 4, 0, 1;
  p.D << 0;
  expect_throw_with<ConfigError>(
      [&] { solve_regulator_equations(p.A, p.B, p.P, p.S, p.C, p.D, p.Q); },
      "the regulator equations (4.13) have no solution: an exosystem eigenvalue (0 + 2i, 0 - 2i) is a "
      "transmission zero");
}

TEST(RegulatorEquations, ExosystemEigenvalueAtAPlantPoleNamesIt) {
  SmallPlant p;
  p.A << 0, 1, 0, -4, 0, 0, 0, 0, -1;  // undamped mode at 2 rad/s
  expect_throw_with<ConfigError>([&] { solve_regulator_equations(p.A, p.B, p.P, p.S, p.C, p.D, p.Q); },
                                 "is a pole of the plant");
}

TEST(RegulatorEquations, ShapesAreChecked) {
  const SmallPlant p;
  expect_throw_with<std::invalid_argument>(
      [&] { solve_regulator_equations(p.A, p.B, p.P, p.S, MatrixXd::Ones(2, 3), p.D, p.Q); }, "C is 2x3");
}

}  // namespace
}  // namespace amb::numerics
