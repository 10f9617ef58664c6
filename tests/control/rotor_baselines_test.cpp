// The model-based, delay-unaware rotor baselines (LQG: rotor_design.hpp, H-infinity: rotor_hinf.hpp)
// against the tuning requirement on the 92-state full model (3.10), sampled by ZOH at the rig rate, in the
// nominal loop (one computation sample, no cable): stable, |S|max < 3 (ISO 14839-3 zone A), output
// sensitivity bandwidth >= 50 Hz; and their delay margins, the figure of the comparison with the TPF
// controller (dissertation 5.1.4).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/control/observer_feedback.hpp"
#include "core/control/pid_controller.hpp"
#include "core/design/axis_controller.hpp"
#include "core/design/closed_loop.hpp"
#include "core/design/delay_margin.hpp"
#include "core/design/rotor_design.hpp"
#include "core/design/rotor_hinf.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/hinf.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "tests/support/golden.hpp"

namespace amb::control {
namespace {

using Complex = std::complex<double>;

// Delay margins measured with these defaults (largest D stable for every loop delay 1..D samples).
constexpr int kLqgDelayMargin = 8;
constexpr int kHinfDelayMargin = 10;

const rotor::RotorModels& models() {
  static const rotor::RotorModels m =
      rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml"));
  return m;
}

const numerics::StateSpace& full_plant() {
  static const numerics::StateSpace p =
      numerics::c2d_zoh(rotor::full_model(models(), 0.0), 1.0 / models().rig.sample_rate_hz);
  return p;
}

const numerics::StateSpace& lqg_controller() {
  static const numerics::StateSpace k = rotor_lqg_controller(models(), 1);
  return k;
}

const RotorHinfDesign& hinf_design() {
  static const RotorHinfDesign d = design_rotor_hinf(models());
  return d;
}

/// The fixed controller's loop delay margin, scanned up to 16 samples and stopped at the first unstable
/// delay.
LoopDelayMargin fixed_delay_margin(const numerics::StateSpace& K) {
  LoopDelayOptions o;
  o.max_delay_steps = 16;
  o.compute_sensitivity = false;
  o.stop_at_first_unstable = true;
  return loop_delay_margin(
      full_plant(), [&K](int) { return K; }, o);
}

Eigen::MatrixXcd response(const numerics::StateSpace& s, Complex z) {
  Eigen::MatrixXcd zA = -s.A.cast<Complex>();
  zA.diagonal().array() += z;
  return s.C.cast<Complex>() * zA.partialPivLu().solve(s.B.cast<Complex>()) + s.D.cast<Complex>();
}

void expect_requirement(const numerics::StateSpace& K, const char* name) {
  SCOPED_TRACE(name);
  ASSERT_LT(closed_loop_spectral_radius(full_plant(), K, 1), 1.0);
  const LoopSensitivity s = sensitivity_peak_and_bandwidth(full_plant(), K, 1);
  EXPECT_LT(s.peak, 3.0) << "at " << s.peak_frequency_hz << " Hz";
  EXPECT_GE(s.bandwidth_hz, 50.0);
  // The -3 dB point is a crossing: just below it S is under the threshold, just above over it.
  const double Ts = full_plant().Ts;
  for (double f : {0.999 * s.bandwidth_hz, 1.001 * s.bandwidth_hz}) {
    const Complex z = std::exp(Complex(0.0, 2.0 * std::numbers::pi * f * Ts));
    const Eigen::MatrixXcd S =
        (Eigen::MatrixXcd::Identity(4, 4) - response(full_plant(), z) * (1.0 / z) * response(K, z)).inverse();
    const double sv = Eigen::JacobiSVD<Eigen::MatrixXcd>(S).singularValues()(0);
    if (f < s.bandwidth_hz) {
      EXPECT_LT(sv, 1.0 / std::sqrt(2.0));
    } else {
      EXPECT_GT(sv, 1.0 / std::sqrt(2.0));
    }
  }
}

// The |S|max of amb-design margin (delay_margin.hpp, Schur form) against a dense LU of every frequency
// response, on each baseline near its peak and elsewhere. A Hessenberg evaluation (SLICOT TB05AD) put
// the PID's peak at 815 near 422 Hz; the dense solve gives 1.08 there and the peak is 18.0 at 252 Hz.
TEST(RotorBaselines, SensitivityPeakAgreesWithADenseSolve) {
  PidController pid(default_rotor_pid_gains(), PidControllerOptions{});
  pid.configure();
  const std::vector<std::pair<const char*, numerics::StateSpace>> controllers = {
      {"pid", *pid.linear_model()}, {"lqg", lqg_controller()}, {"hinf", hinf_design().controller}};
  const double Ts = full_plant().Ts;
  for (const auto& [name, K] : controllers) {
    SCOPED_TRACE(name);
    const SensitivityPeak peak = output_sensitivity_peak(full_plant(), K, 1);
    const LoopSensitivity dense = sensitivity_peak_and_bandwidth(full_plant(), K, 1, 4000);
    EXPECT_NEAR(peak.peak, dense.peak, 2e-3 * dense.peak)
        << peak.frequency_hz << " / " << dense.peak_frequency_hz;
    for (double f : {10.0, dense.peak_frequency_hz, 421.814, 1005.0, 4000.0}) {
      const Complex z = std::exp(Complex(0.0, 2.0 * std::numbers::pi * f * Ts));
      const Eigen::MatrixXcd S =
          (Eigen::MatrixXcd::Identity(4, 4) - response(full_plant(), z) * (1.0 / z) * response(K, z))
              .inverse();
      EXPECT_LT((output_sensitivity_matrix(full_plant(), K, 1, f) - S).norm(), 1e-8 * S.norm()) << f << " Hz";
    }
  }
}

TEST(RotorLqgBaseline, MeetsTheRequirementOnTheFullModel) { expect_requirement(lqg_controller(), "lqg"); }

TEST(RotorLqgBaseline, DelayMarginIsTheMeasuredOne) {
  const LoopDelayMargin m = fixed_delay_margin(lqg_controller());
  EXPECT_EQ(m.margin_steps, kLqgDelayMargin);
  EXPECT_EQ(m.first_unstable_steps, kLqgDelayMargin + 1);
  ASSERT_EQ(m.points.size(), static_cast<std::size_t>(kLqgDelayMargin + 1));
  EXPECT_GT(m.points.back().spectral_radius, 1.0);
}

TEST(RotorLqgBaseline, ObserverDesignOnBothAxesIsTheReplicatedController) {
  // design_rotor_lqg (for ObserverFeedbackController) and rotor_lqg_controller (for
  // StateSpaceController) are the same controller.
  const ObserverFeedbackDesign d = design_rotor_lqg(models().rig, 1);
  ASSERT_EQ(d.Phi.rows(), 36);
  ASSERT_EQ(d.Gamma.cols(), 4);
  ASSERT_EQ(d.C.rows(), 4);
  const numerics::StateSpace a = to_state_space(d);
  const numerics::StateSpace& b = lqg_controller();
  EXPECT_NEAR(closed_loop_spectral_radius(full_plant(), a, 1),
              closed_loop_spectral_radius(full_plant(), b, 1), 1e-8);
  for (double f : {3.0, 80.0, 700.0, 4000.0}) {
    const Complex z = std::exp(Complex(0.0, 2.0 * std::numbers::pi * f * d.Ts));
    EXPECT_LT((response(a, z) - response(b, z)).norm(), 1e-9 * response(b, z).norm()) << f << " Hz";
  }
  // The delay-aware variant (predicting over L samples) on both axes is also well posed.
  const ObserverFeedbackDesign d3 = design_rotor_lqg(models().rig, 3);
  EXPECT_EQ(d3.Kb.cols(), 12);
  EXPECT_LT(closed_loop_spectral_radius(full_plant(), to_state_space(d3), 3), 1.0);
}

TEST(RotorLqgBaseline, BadTuningThrows) {
  RotorLqgTuning t;
  t.output_weight = 0.0;
  EXPECT_THROW(rotor_lqg_controller(models(), 1, t), std::invalid_argument);
  EXPECT_THROW(rotor_lqg_controller(models(), 0), std::invalid_argument);
}

// Golden: SciPy (solve_discrete_are, expm, eigvals) redoes the axis LQG from the same model and weights
// (tests/control/golden/rotor_lqg.py on the in.mat written here). Its numbers are committed as rotor_lqg.txt,
// so the comparison holds without SciPy; with SciPy the script runs again and must still agree with them.
TEST(RotorLqgBaseline, MatchesScipy) {
  const RotorLqgTuning t;
  const ObserverFeedbackDesign d = design_axis_lqg(models(), 1, t);
  const numerics::StateSpace axis = axis_lqg_plant(models());
  const auto dir = std::filesystem::temp_directory_path() / ("rotor_baselines_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string in = (dir / "in.mat").string();
  {
    numerics::MatWriter w(in);
    w.put("A", axis.A);
    w.put("B", axis.B);
    w.put("C", axis.C);
    w.put("Ts", d.Ts);
    w.put("qy", t.output_weight);
    w.put("r", t.input_weight);
    w.put("qn", t.process_noise);
    w.put("rn", t.sensor_noise);
    w.put("Pf", full_plant().A);
    w.put("Gf", full_plant().B);
    w.put("Cf", full_plant().C);
    w.put("d_check", static_cast<double>(kLqgDelayMargin + 1));
  }
  // SciPy's own run-to-run agreement is far tighter than its agreement with SLICOT below.
  const std::vector<double> golden =
      test::committed_golden("tests/control/golden/rotor_lqg", 1e-9, 1e-12, in);
  std::filesystem::remove_all(dir);
  const int n = static_cast<int>(d.Phi.rows());
  const std::size_t nk = 2 * (n + 2), nm = 2 * n;
  ASSERT_EQ(golden.size(), nk + nm + 2);
  const std::vector<double> K(golden.begin(), golden.begin() + nk),
      M(golden.begin() + nk, golden.begin() + nk + nm), rho(golden.begin() + nk + nm, golden.end());
  Eigen::MatrixXd Kc(2, n + 2);
  Kc << d.Kx, d.Kb;
  const Eigen::MatrixXd Kp =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(K.data(), 2,
                                                                                               n + 2);
  const Eigen::MatrixXd Mp =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(M.data(), n,
                                                                                               2);
  // The DARE of the LQR is still ill-conditioned in balanced coordinates (SB02OD and SciPy agree to about
  // 4e-5 in the gain); the Kalman DARE agrees to 1e-6 and the closed loops to 1e-6 in spectral radius.
  EXPECT_LT((Kc - Kp).norm(), 2e-4 * Kp.norm());
  EXPECT_LT((d.M - Mp).norm(), 1e-6 * Mp.norm());
  EXPECT_NEAR(closed_loop_spectral_radius(full_plant(), lqg_controller(), 1), rho[0], 1e-6);
  EXPECT_NEAR(closed_loop_spectral_radius(full_plant(), lqg_controller(), kLqgDelayMargin + 1), rho[1], 1e-5);
  EXPECT_GT(rho[1], 1.0);
}

TEST(RotorHinfBaseline, AchievesTheRequestedGamma) {
  const RotorHinfDesign& d = hinf_design();
  EXPECT_GT(d.gamma, d.gamma_min);
  EXPECT_LT(d.achieved_gamma, d.gamma);
  // Recomputed independently of the wrapper: the weighted closed loop is stable with ||Tzw|| < gamma.
  const numerics::StateSpace cl = numerics::lft_lower(d.weighted_plant, d.axis_controller, 2, 2);
  ASSERT_TRUE(numerics::is_stable(cl));
  EXPECT_LT(numerics::hinf_norm(cl), d.gamma);
  EXPECT_NEAR(numerics::hinf_norm(cl), d.achieved_gamma, 1e-6 * d.gamma);
  // gamma_min is (up to the bisection tolerance) the optimum: 0.97 gamma_min is infeasible.
  EXPECT_THROW(numerics::hinf_discrete(d.weighted_plant, 2, 2, 0.97 * d.gamma_min), std::runtime_error);
  EXPECT_EQ(d.controller.inputs(), 4);
  EXPECT_EQ(d.controller.outputs(), 4);
  EXPECT_DOUBLE_EQ(d.controller.Ts, full_plant().Ts);
}

TEST(RotorHinfBaseline, MeetsTheRequirementOnTheFullModel) {
  expect_requirement(hinf_design().controller, "hinf");
}

TEST(RotorHinfBaseline, DelayMarginIsTheMeasuredOne) {
  const LoopDelayMargin m = fixed_delay_margin(hinf_design().controller);
  EXPECT_EQ(m.margin_steps, kHinfDelayMargin);
  EXPECT_EQ(m.first_unstable_steps, kHinfDelayMargin + 1);
}

TEST(RotorHinfBaseline, ReducedToEighteenStatesPerAxisKeepsTheRequirementAndTheMargin) {
  RotorHinfWeights w;
  w.reduced_order = 18;
  const RotorHinfDesign d = design_rotor_hinf(models(), w);
  ASSERT_EQ(d.axis_controller.states(), 18);
  ASSERT_EQ(d.controller.states(), 36);
  expect_requirement(d.controller, "hinf reduced to 18");
  EXPECT_EQ(fixed_delay_margin(d.controller).margin_steps, kHinfDelayMargin);
}

TEST(RotorHinfBaseline, BadWeightsThrow) {
  RotorHinfWeights w;
  w.sensitivity_peak = 0.5;
  EXPECT_THROW(design_rotor_hinf(models(), w), std::invalid_argument);
  w = {};
  w.gamma_backoff = 1.0;
  EXPECT_THROW(design_rotor_hinf(models(), w), std::invalid_argument);
}

TEST(ReplicateAxes, MapsTheAxisChannels) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  numerics::StateSpace k;
  k.Ts = 1e-3;
  k.A = Eigen::MatrixXd::NullaryExpr(3, 3, [&] { return 0.2 * g(rng); });
  k.B = Eigen::MatrixXd::NullaryExpr(3, 2, [&] { return g(rng); });
  k.C = Eigen::MatrixXd::NullaryExpr(2, 3, [&] { return g(rng); });
  k.D = Eigen::MatrixXd::NullaryExpr(2, 2, [&] { return g(rng); });
  const numerics::StateSpace r = replicate_axes(k);
  ASSERT_EQ(r.states(), 6);
  ASSERT_EQ(r.inputs(), 4);
  ASSERT_EQ(r.outputs(), 4);
  EXPECT_EQ(r.input_names, (std::vector<std::string>{"NDEX", "NDEY", "DEX", "DEY"}));
  EXPECT_DOUBLE_EQ(r.Ts, k.Ts);
  const Complex z = std::exp(Complex(0.0, 0.7));
  const Eigen::MatrixXcd Ka = response(k, z), Kr = response(r, z);
  const int x[2] = {0, 2}, y[2] = {1, 3};  // NDEX, DEX and NDEY, DEY
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      EXPECT_LT(std::abs(Kr(x[i], x[j]) - Ka(i, j)), 1e-12) << i << j;
      EXPECT_LT(std::abs(Kr(y[i], y[j]) - Ka(i, j)), 1e-12) << i << j;
      EXPECT_EQ(Kr(x[i], y[j]), Complex(0.0)) << "x output from a y input";
      EXPECT_EQ(Kr(y[i], x[j]), Complex(0.0)) << "y output from an x input";
    }
  }
  numerics::StateSpace bad = k;
  bad.C = Eigen::MatrixXd::Zero(3, 3);
  bad.D = Eigen::MatrixXd::Zero(3, 2);
  EXPECT_THROW(replicate_axes(bad), std::invalid_argument);
}

TEST(ReplicateAxes, ObserverDesignMatchesTheStateSpaceCopy) {
  const ObserverFeedbackDesign a = design_axis_lqg(models(), 2);
  const numerics::StateSpace one = to_state_space(replicate_axes(a));
  const numerics::StateSpace two = replicate_axes(to_state_space(a));
  ASSERT_EQ(one.states(), two.states());
  for (double f : {1.0, 150.0, 2500.0}) {
    const Complex z = std::exp(Complex(0.0, 2.0 * std::numbers::pi * f * a.Ts));
    EXPECT_LT((response(one, z) - response(two, z)).norm(), 1e-9 * response(two, z).norm()) << f << " Hz";
  }
}

}  // namespace
}  // namespace amb::control
