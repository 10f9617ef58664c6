#include "core/numerics/hinf.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <iostream>
#include <stdexcept>

#include "core/numerics/discretize.hpp"
#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;
using testing::expect_throw_with;

/// One unsupported AMB axis (negative stiffness: x'' = 25 x + u + d) with
///   w = [d; v] (force disturbance, sensor noise), u = control force,
///   z = [x; 0.1 u], y = x + 0.1 v.
StateSpace amb_axis_plant() {
  StateSpace P;
  P.A.resize(2, 2);
  P.A << 0, 1, 25, 0;
  P.B.resize(2, 3);
  P.B << 0, 0, 0,  //
      1, 0, 1;
  P.C.resize(3, 2);
  P.C << 1, 0,  //
      0, 0,     //
      1, 0;
  P.D.resize(3, 3);
  P.D << 0, 0, 0,  //
      0, 0, 0.1,   //
      0, 0.1, 0;
  P.input_names = {"d", "v", "u"};
  P.output_names = {"z_x", "z_u", "y"};
  return P;
}

/// Peak of sigma_max(G(j w)) (or G(e^{j w Ts})) over a log grid: an estimate independent of AB13DD.
double sweep_peak(const StateSpace& s) {
  double peak = 0.0;
  const int n = s.states();
  for (int k = 0; k <= 4000; ++k) {
    const double w = std::pow(10.0, -3.0 + 7.0 * k / 4000.0);
    if (s.is_discrete() && w * s.Ts > M_PI) break;
    const std::complex<double> lambda =
        s.is_discrete() ? std::exp(std::complex<double>(0, w * s.Ts)) : std::complex<double>(0, w);
    const Eigen::MatrixXcd M = lambda * Eigen::MatrixXcd::Identity(n, n) - s.A.cast<std::complex<double>>();
    const Eigen::MatrixXcd G =
        s.C.cast<std::complex<double>>() * M.partialPivLu().solve(s.B.cast<std::complex<double>>()) +
        s.D.cast<std::complex<double>>();
    peak = std::max(peak, Eigen::JacobiSVD<Eigen::MatrixXcd>(G).singularValues()(0));
  }
  return peak;
}

/// Smallest gamma (to 1e-4 relative) for which the synthesis succeeds, by bisection.
template <typename Synth>
double bisect_gamma(Synth synth, double lo, double hi) {
  while (hi / lo > 1.0 + 1e-4) {
    const double mid = std::sqrt(lo * hi);
    try {
      synth(mid);
      hi = mid;
    } catch (const std::runtime_error&) {
      lo = mid;
    }
  }
  return hi;
}

TEST(HinfNorm, GoldenClosedFormResonance) {
  // G = wn^2 / (s^2 + 2 zeta wn s + wn^2): peak 1 / (2 zeta sqrt(1 - zeta^2)) for zeta < 1/sqrt2.
  const double wn = 10.0, zeta = 0.1;
  StateSpace s;
  s.A.resize(2, 2);
  s.A << 0, 1, -wn * wn, -2 * zeta * wn;
  s.B.resize(2, 1);
  s.B << 0, wn * wn;
  s.C = MatrixXd::Zero(1, 2);
  s.C(0, 0) = 1;
  s.D = MatrixXd::Zero(1, 1);
  EXPECT_NEAR(hinf_norm(s), 1.0 / (2 * zeta * std::sqrt(1 - zeta * zeta)), 1e-8);
}

TEST(HinfContinuous, StabilizesAndAchievesRequestedGamma) {
  const StateSpace P = amb_axis_plant();
  const double gamma_opt = bisect_gamma([&](double g) { hinf_continuous(P, 1, 1, g); }, 1e-3, 1e3);
  // Golden gamma_opt from the DGKF conditions (Doyle, Glover, Khargonekar, Francis 1989; valid here since
  // D11 = 0, C1'D12 = 0, B1 D21' = 0) bisected in NumPy/SciPy 1.10.1, independent of SLICOT:
  //   H = [[A, B1B1'/g^2 - B2B2'/0.01], [-C1'C1, -A']], J = [[A', C1'C1/g^2 - C2'C2/0.01], [-B1B1', -A]];
  //   g feasible iff H, J have no imaginary-axis eigenvalues, X = Ric(H) >= 0, Y = Ric(J) >= 0 (stable
  //   subspace via scipy.linalg.schur(sort='lhp')) and rho(XY) < g^2.
  //   /usr/bin/python3 tests/numerics/golden/hinf_gamma_opt.py  ->  1.057103980623511
  EXPECT_NEAR(gamma_opt, 1.057103980623511, 2e-4);
  const double gamma = 1.1 * gamma_opt;
  const HinfResult r = hinf_continuous(P, 1, 1, gamma);
  std::cout << "continuous: gamma_opt ~ " << gamma_opt << ", requested " << gamma << ", achieved "
            << r.achieved_gamma << "\n";
  EXPECT_EQ(r.gamma, gamma);
  EXPECT_EQ(r.controller.states(), 2);
  EXPECT_EQ(r.controller.input_names, std::vector<std::string>{"y"});
  EXPECT_EQ(r.controller.output_names, std::vector<std::string>{"u"});
  const StateSpace cl = lft_lower(P, r.controller, 1, 1);
  EXPECT_TRUE(is_hurwitz(cl.A));
  EXPECT_LT(r.achieved_gamma, gamma);
  EXPECT_GT(r.achieved_gamma, gamma_opt * (1 - 1e-3));  // no controller does better than gamma_opt
  const double sweep = sweep_peak(cl);
  EXPECT_LE(sweep, r.achieved_gamma * (1 + 1e-8));
  EXPECT_GT(sweep, r.achieved_gamma * 0.99);
  expect_throw_with<std::runtime_error>([&] { hinf_continuous(P, 1, 1, 0.9 * gamma_opt); }, "SB10FD");
}

TEST(HinfDiscrete, StabilizesAndAchievesRequestedGamma) {
  StateSpace P = amb_axis_plant();
  const Discretized d = c2d_zoh(P.A, P.B, 0.01);
  P.A = d.Ad;
  P.B = d.Bd;
  P.Ts = 0.01;
  const double gamma_opt = bisect_gamma([&](double g) { hinf_discrete(P, 1, 1, g); }, 1e-3, 1e3);
  const double gamma = 1.1 * gamma_opt;
  const HinfResult r = hinf_discrete(P, 1, 1, gamma);
  std::cout << "discrete: gamma_opt ~ " << gamma_opt << ", requested " << gamma << ", achieved "
            << r.achieved_gamma << "\n";
  const StateSpace cl = lft_lower(P, r.controller, 1, 1);
  EXPECT_EQ(r.controller.Ts, 0.01);
  EXPECT_TRUE(is_schur(cl.A));
  EXPECT_LT(r.achieved_gamma, gamma);
  EXPECT_GT(r.achieved_gamma, gamma_opt * (1 - 1e-3));
  const double sweep = sweep_peak(cl);
  EXPECT_LE(sweep, r.achieved_gamma * (1 + 1e-8));
  EXPECT_GT(sweep, r.achieved_gamma * 0.99);
  expect_throw_with<std::runtime_error>([&] { hinf_discrete(P, 1, 1, 0.9 * gamma_opt); }, "SB10DD");
}

TEST(HinfContinuous, BadPartitionThrows) {
  const StateSpace P = amb_axis_plant();
  expect_throw_with<std::invalid_argument>([&] { hinf_continuous(P, 3, 1, 1.0); }, "ncon = 3");
  expect_throw_with<std::invalid_argument>([&] { hinf_continuous(P, 1, 1, -1.0); }, "gamma = -1");
  expect_throw_with<std::invalid_argument>([&] { hinf_discrete(P, 1, 1, 1.0); }, "must be discrete");
}

}  // namespace
}  // namespace amb::numerics
