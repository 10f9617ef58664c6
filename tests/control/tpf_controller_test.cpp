// The output-feedback TPF controller (5.5) on the flexible rotor: its linear model against its update(),
// the closed loop on the full 92-state plant against an independent SciPy computation, the committed
// design against (4.9), real-time safety and untrusted input.
#include "core/control/tpf_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "core/design/axis_controller.hpp"
#include "core/design/closed_loop.hpp"
#include "core/design/delay_margin.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/model_reduction.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/tpf/tpf_conditions.hpp"
#include "core/util/error.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::control {
namespace {

constexpr const char* kDesign = "configs/controllers/rotor_tpf_axis.mat";
constexpr double kTs = 1.0 / 12000.0;

class TpfControllerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    models_ =
        new rotor::RotorModels(rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml")));
    axis_ = new numerics::StateSpace(rotor::axis_design_model(*models_));
    full_ = new numerics::StateSpace(numerics::c2d_zoh(rotor::full_model(*models_, 0.0), kTs));
    gain_ = new TpfGain(load_tpf_gain(kDesign));
  }
  static void TearDownTestSuite() {
    delete models_;
    delete axis_;
    delete full_;
    delete gain_;
  }
  static TpfController make(const TpfOptions& o) {
    return TpfController(design_tpf_axis(*axis_, gain_->K, o), {{0, 2}, {1, 3}}, 4, 10.0, 10.0);
  }
  /// Configured and active, ready for update().
  static std::unique_ptr<TpfController> running(const TpfOptions& o) {
    auto c = std::make_unique<TpfController>(design_tpf_axis(*axis_, gain_->K, o),
                                             std::vector<std::vector<int>>{{0, 2}, {1, 3}}, 4, 10.0, 10.0);
    c->configure();
    c->activate();
    return c;
  }
  static void expect_linear_model_reproduces_update(const TpfOptions& o);
  static double rho(const TpfOptions& o) {
    TpfController c = make(o);
    c.configure();
    return closed_loop_spectral_radius(*full_, *c.linear_model(), o.loop_delay_steps);
  }
  static TpfOptions plain(int L, TpfOptions::Predictor predictor = TpfOptions::Predictor::kTruncated) {
    TpfOptions o;
    o.predictor = predictor;
    o.loop_delay_steps = L;
    o.notch_hz = 0.0;
    o.integral_gain = 0.0;
    return o;
  }
  static rotor::RotorModels* models_;
  static numerics::StateSpace* axis_;
  static numerics::StateSpace* full_;
  static TpfGain* gain_;
};
rotor::RotorModels* TpfControllerTest::models_ = nullptr;
numerics::StateSpace* TpfControllerTest::axis_ = nullptr;
numerics::StateSpace* TpfControllerTest::full_ = nullptr;
TpfGain* TpfControllerTest::gain_ = nullptr;

TEST_F(TpfControllerTest, CommittedDesignSatisfiesTheDelayConditionsAndMatchesTheRig) {
  const numerics::MatReader r(kDesign);
  double margin = 0.0;
  EXPECT_TRUE(tpf::verify_tpf_conditions(gain_->A, gain_->B, r.matrix("W"), gain_->alpha, gain_->omega,
                                         gain_->delay_bound_s, &margin));
  EXPECT_GT(margin, 0.0);
  // The design belongs to the rig's current single-axis model; a changed rig file must be redesigned.
  EXPECT_LT((gain_->A - axis_->A).norm(), 1e-9 * axis_->A.norm());
  EXPECT_LT((gain_->B - axis_->B).norm(), 1e-9 * axis_->B.norm());
  // K = -B' W^-1 (4.8).
  EXPECT_LT((gain_->K + gain_->B.transpose() * r.matrix("W").inverse()).norm(), 1e-6 * gain_->K.norm());
  // The path-following reached beyond the dissertation's 2.02e-4 s on this model.
  EXPECT_GT(gain_->delay_bound_s, 2.02e-4);
}

TEST_F(TpfControllerTest, PredictorIsTheStateTransitionOverTheLoopDelay) {
  const TpfAxisDesign d = design_tpf_axis(*axis_, gain_->K, plain(8));
  const Eigen::MatrixXd expected = gain_->K * numerics::expm(axis_->A * (8 * kTs));
  EXPECT_LT((d.Kp - expected).norm(), 1e-12 * expected.norm());
}

TEST_F(TpfControllerTest, FullPredictorWeighsEachCommandInFlightByItsRemainingTransition) {
  const int L = 6;
  const TpfAxisDesign d = design_tpf_axis(*axis_, gain_->K, plain(L, TpfOptions::Predictor::kFull));
  ASSERT_EQ(d.Kb.cols(), L * 2);
  const numerics::Discretized z = numerics::c2d_zoh(axis_->A, axis_->B, kTs);
  for (int j = 0; j < L; ++j) {
    // u[k-L+j] still acts over L-1-j samples after the one it enters: K Phi^{L-1-j} Gamma.
    Eigen::MatrixXd expected = z.Bd;
    for (int i = 0; i < L - 1 - j; ++i) expected = z.Ad * expected;
    expected = gain_->K * expected;
    EXPECT_LT((d.Kb.middleCols(2 * j, 2) - expected).norm(), 1e-10 * expected.norm()) << "j = " << j;
  }
  EXPECT_EQ(design_tpf_axis(*axis_, gain_->K, plain(L)).Kb.size(), 0);
  EXPECT_EQ(parse_tpf_predictor("full"), TpfOptions::Predictor::kFull);
  try {
    (void)parse_tpf_predictor("exact");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("controller.predictor = \"exact\""), std::string::npos) << e.what();
  }
}

class TpfPredictorTest : public TpfControllerTest,
                         public ::testing::WithParamInterface<TpfOptions::Predictor> {};

TEST_P(TpfPredictorTest, LinearModelReproducesUpdate) {
  for (double disturbance_noise : {0.0, 1e-5}) {
    SCOPED_TRACE("disturbance_noise = " + std::to_string(disturbance_noise));
    TpfOptions o;  // notch and integrator on
    o.loop_delay_steps = 5;
    o.predictor = GetParam();
    o.disturbance_noise = disturbance_noise;
    expect_linear_model_reproduces_update(o);
  }
}

void TpfControllerTest::expect_linear_model_reproduces_update(const TpfOptions& o) {
  auto c = running(o);
  const numerics::StateSpace s = *c->linear_model();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(s.states());
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  double worst = 0.0, scale = 0.0;
  for (int k = 0; k < 400; ++k) {
    ControllerInput in;
    in.step = k;
    in.sensor_V.size = 4;
    Eigen::VectorXd y(4);
    for (int i = 0; i < 4; ++i) in.sensor_V[static_cast<std::size_t>(i)] = y[i] = noise(rng);
    ControllerOutput out;
    c->update(in, out);
    ASSERT_FALSE(out.saturated);
    const Eigen::VectorXd u = s.C * x + s.D * y;
    x = s.A * x + s.B * y;
    for (int i = 0; i < 4; ++i) {
      worst = std::max(worst, std::abs(u[i] - out.command_V[static_cast<std::size_t>(i)]));
      scale = std::max(scale, std::abs(u[i]));
    }
  }
  EXPECT_GT(scale, 1e-4);
  EXPECT_LT(worst, 1e-10 * scale);
}

TEST_P(TpfPredictorTest, UpdateAndForecastDoNotAllocate) {
  TpfOptions o;
  o.loop_delay_steps = 8;
  o.predictor = GetParam();
  auto c = running(o);
  ControllerInput in;
  in.sensor_V.size = 4;
  ControllerOutput out;
  std::array<double, kMaxForecastValues> forecast{};
  test::AllocationCounter counter;
  for (int k = 0; k < 1000; ++k) {
    in.step = k;
    for (std::size_t i = 0; i < 4; ++i) in.sensor_V[i] = 0.01 * std::sin(0.01 * k + static_cast<double>(i));
    c->update(in, out);
    ASSERT_EQ(c->forecast(c->max_forecast_steps(), forecast), c->max_forecast_steps());
  }
  c->deactivate();
  EXPECT_EQ(counter.count(), 0u);
}

// The forecast a command carries is exactly what the controller computes when the next samples bring no
// value (the observer runs on its model alone), step by step; it is not the last command held.
TEST_P(TpfPredictorTest, ForecastIsWhatUpdateGivesWhenNoSampleComes) {
  for (double disturbance_noise : {0.0, 1e-5}) {
    SCOPED_TRACE("disturbance_noise = " + std::to_string(disturbance_noise));
    TpfOptions o = plain(6, GetParam());
    o.disturbance_noise = disturbance_noise;
    auto c = running(o);
    const int H = c->max_forecast_steps();
    ASSERT_EQ(H, static_cast<int>(kMaxForecastValues) / 4);
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0.0, 0.01);
    ControllerInput in;
    in.sensor_V.size = 4;
    ControllerOutput out;
    std::int64_t k = 0;
    for (; k < 300; ++k) {
      in.step = k;
      for (std::size_t i = 0; i < 4; ++i) in.sensor_V[i] = noise(rng);
      c->update(in, out);
    }
    std::array<double, kMaxForecastValues> forecast{};
    ASSERT_EQ(c->forecast(H + 5, forecast), H) << "at most max_forecast_steps()";
    const ChannelVector last = out.command_V;
    double worst = 0.0, scale = 0.0, from_hold = 0.0;
    for (int i = 0; i < H; ++i, ++k) {
      in.step = k;
      for (std::size_t j = 0; j < 4; ++j) in.sensor_V[j] = std::numeric_limits<double>::quiet_NaN();
      c->update(in, out);
      for (std::size_t j = 0; j < 4; ++j) {
        const double f = forecast[static_cast<std::size_t>(i) * 4 + j];
        worst = std::max(worst, std::abs(f - out.command_V[j]));
        scale = std::max(scale, std::abs(out.command_V[j]));
        from_hold = std::max(from_hold, std::abs(f - last[j]));
      }
    }
    EXPECT_GT(scale, 1e-4);
    EXPECT_LT(worst, 1e-10 * scale);
    EXPECT_GT(from_hold, 0.1 * scale) << "the forecast should move, not hold the last command";
  }
}

TEST_F(TpfControllerTest, ForecastStartsWithTheNextUpdateWithNotchAndIntegrator) {
  TpfOptions o;  // notch and integrator on: they hold through the forecast, so its first step is exact
  o.loop_delay_steps = 8;
  auto c = running(o);
  ControllerInput in;
  in.sensor_V.size = 4;
  ControllerOutput out;
  for (std::int64_t k = 0; k < 200; ++k) {
    in.step = k;
    for (std::size_t i = 0; i < 4; ++i) in.sensor_V[i] = 0.01 * std::sin(0.05 * k + static_cast<double>(i));
    c->update(in, out);
  }
  std::array<double, kMaxForecastValues> forecast{};
  ASSERT_EQ(c->forecast(3, forecast), 3);
  in.step = 200;
  for (std::size_t i = 0; i < 4; ++i) in.sensor_V[i] = std::numeric_limits<double>::quiet_NaN();
  c->update(in, out);
  for (std::size_t j = 0; j < 4; ++j) EXPECT_NEAR(forecast[j], out.command_V[j], 1e-12);
  // Before activate() and for no steps there is nothing to forecast.
  TpfController idle = make(o);
  idle.configure();
  EXPECT_EQ(idle.forecast(3, forecast), 0);
  EXPECT_EQ(c->forecast(0, forecast), 0);
}

INSTANTIATE_TEST_SUITE_P(BothPredictors, TpfPredictorTest,
                         ::testing::Values(TpfOptions::Predictor::kTruncated, TpfOptions::Predictor::kFull),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST_F(TpfControllerTest, ClosedLoopOnTheFullPlantMatchesScipy) {
  // tests/control/golden/tpf_rotor_rho.py (the command is in its docstring): an independent construction
  // of the same loop (no notch, no integrator) from the exported .mat files. The slowest pole at small
  // L is a nearly repeated pair of the plant, sensitive to rounding at the 1e-7 level.
  EXPECT_NEAR(rho(plain(3)), 0.9973066968, 1e-6);
  EXPECT_NEAR(rho(plain(8)), 0.9973091044, 1e-6);
  // 1e-7: two Xeons with different BLAS kernels differ by 1.3e-8 here.
  EXPECT_NEAR(rho(plain(15)), 0.9985047472, 1e-7);
  EXPECT_NEAR(rho(plain(16)), 1.0028080843, 1e-7);
  // The same script with "full": the commands in flight fed back too. Where the truncated loop is lost
  // (16 samples and beyond) this one keeps the spectral radius of the delay-free design.
  constexpr auto kFull = TpfOptions::Predictor::kFull;
  EXPECT_NEAR(rho(plain(3, kFull)), 0.9973059526, 1e-6);
  EXPECT_NEAR(rho(plain(16, kFull)), 0.9973047576, 1e-6);
  EXPECT_NEAR(rho(plain(20, kFull)), 0.9973035655, 1e-6);
  EXPECT_NEAR(rho(plain(30, kFull)), 0.9972996625, 1e-5);
}

TEST_F(TpfControllerTest, ConfiguredControllerHoldsFifteenSamplesOnTheFullPlant) {
  // The controller as the experiments run it (notch at 1005 Hz, integrator), horizon = loop delay.
  for (int L : {1, 3, 8, 10, 15}) {
    TpfOptions o;
    o.loop_delay_steps = L;
    EXPECT_LT(rho(o), 1.0) << "L = " << L;
  }
  TpfOptions o;
  o.loop_delay_steps = 16;
  EXPECT_GT(rho(o), 1.0);
}

TEST_F(TpfControllerTest, ConfiguredFullPredictorHoldsThirtyTwoSamplesAndToleratesAWrongHorizon) {
  // The controller of rotor_levitation_tpf_full_20ts (notch, no integrator, the gravity load estimated
  // with disturbance_noise 1e-5) with the commands in flight fed back: stable where the truncated one is
  // lost, up to 32 samples (amb-design margin, matched), and when built for 20 samples stable on a loop
  // of 13 to 26.
  auto options = [](int L) {
    TpfOptions o;
    o.loop_delay_steps = L;
    o.integral_gain = 0.0;
    o.disturbance_noise = 1e-5;
    o.predictor = TpfOptions::Predictor::kFull;
    return o;
  };
  for (int L : {1, 8, 16, 20, 25, 30, 32}) {
    const double r = rho(options(L));
    RecordProperty("rho_full_L" + std::to_string(L), std::to_string(r));
    EXPECT_LT(r, 1.0) << "L = " << L;
  }
  // Between 33 and 36 samples the radius is within a few per cent of 1 and which of those delays come out
  // stable depends on the last bits of the arithmetic: one Xeon gave 1.04 at 33 and stable at 34-36,
  // another stable at 33-34 and unstable at 35-36. From 37 on the loop is lost on both.
  for (int L : {37, 38, 40}) EXPECT_GT(rho(options(L)), 1.0) << "L = " << L;
  TpfController c = make(options(20));
  c.configure();
  const numerics::StateSpace k = *c.linear_model();
  for (int d : {12, 13, 26, 27}) {
    const double r = closed_loop_spectral_radius(*full_, k, d);
    RecordProperty("rho_full_built20_d" + std::to_string(d), std::to_string(r));
    if (d == 12 || d == 27) {
      EXPECT_GT(r, 1.0) << "d = " << d;
    } else {
      EXPECT_LT(r, 1.0) << "d = " << d;
    }
  }
}

TEST_F(TpfControllerTest, EstimatedInputDisturbanceLeavesNoOffset) {
  // The discrete design model with a constant disturbance of 0.5 V at both inputs (a gravity load) and a
  // loop delay of 8 samples, closed by update(): without integrator and without the estimate the outputs
  // settle off zero; with disturbance_noise > 0 the estimate cancels the load and they return to zero.
  const numerics::Discretized z = numerics::c2d_zoh(axis_->A, axis_->B, kTs);
  auto settled_offset = [&](double disturbance_noise) {
    TpfOptions o = plain(8, TpfOptions::Predictor::kFull);
    o.disturbance_noise = disturbance_noise;
    auto c = running(o);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(axis_->states());
    std::vector<Eigen::Vector2d> in_flight(8, Eigen::Vector2d::Zero());
    ControllerInput in;
    in.sensor_V.size = 4;
    ControllerOutput out;
    Eigen::Vector2d y = Eigen::Vector2d::Zero();
    for (int k = 0; k < 24000; ++k) {  // 2 s
      y = axis_->C * x;
      in.step = k;
      in.sensor_V[0] = y[0];  // axis 0 reads channels 0 and 2
      in.sensor_V[2] = y[1];
      c->update(in, out);
      const Eigen::Vector2d applied = in_flight[static_cast<std::size_t>(k % 8)];
      in_flight[static_cast<std::size_t>(k % 8)] = Eigen::Vector2d(out.command_V[0], out.command_V[2]);
      x = z.Ad * x + z.Bd * (applied + Eigen::Vector2d(0.5, 0.5));
    }
    return y.cwiseAbs().maxCoeff();
  };
  const double without = settled_offset(0.0), with = settled_offset(1e-5);
  RecordProperty("offset_without_V", std::to_string(without));
  RecordProperty("offset_with_V", std::to_string(with));
  EXPECT_GT(without, 1e-2);
  EXPECT_LT(with, 1e-3 * without);
}

TEST_F(TpfControllerTest, SensitivityOfTheFullPredictorMatchesADirectSolve) {
  // The full-predictor controller is large and far from normal (the delay line with the gains on it):
  // its frequency response by an unbalanced Hessenberg form was off by up to 4x at L = 17 (|S| 10.08
  // instead of 2.51 at 142 Hz). Checked against a dense complex LU at each frequency, and the peak
  // against tests/control/golden/tpf_rotor_rho.py (full smax 17).
  for (int L : {10, 17}) {
    TpfController c = make(plain(L, TpfOptions::Predictor::kFull));
    c.configure();
    const numerics::StateSpace k = *c.linear_model();
    auto response = [](const numerics::StateSpace& s, std::complex<double> z) {
      using M = Eigen::MatrixXcd;
      const M zi = z * M::Identity(s.states(), s.states()) - s.A.cast<std::complex<double>>();
      return M(s.C.cast<std::complex<double>>() * zi.partialPivLu().solve(s.B.cast<std::complex<double>>()) +
               s.D.cast<std::complex<double>>());
    };
    for (double f : {30.0, 100.0, 142.0, 228.0, 1005.0}) {
      const std::complex<double> z = std::polar(1.0, 2.0 * std::numbers::pi * f * kTs);
      const Eigen::MatrixXcd direct =
          (Eigen::MatrixXcd::Identity(4, 4) - std::pow(z, -L) * response(*full_, z) * response(k, z))
              .inverse();
      const Eigen::MatrixXcd schur = output_sensitivity_matrix(*full_, k, L, f);
      EXPECT_LT((schur - direct).norm(), 1e-6 * direct.norm()) << "L = " << L << ", f = " << f << " Hz";
    }
  }
  TpfController c = make(plain(17, TpfOptions::Predictor::kFull));
  c.configure();
  const SensitivityPeak peak = output_sensitivity_peak(*full_, *c.linear_model(), 17);
  RecordProperty("s_max_full_L17", std::to_string(peak.peak));
  EXPECT_NEAR(peak.peak, 2.626482, 2e-3) << "at " << peak.frequency_hz << " Hz";
}

TEST_F(TpfControllerTest, HankelReducedControllerKeepsTheIntegratorsAndTheLoop) {
  // Section 5.1.4 reduced the controller to 14 states per axis. Here the axis controller at L = 3 has
  // 18 + 6 + 2 + 4 = 30 states; reduced by AB09ND it keeps the 2 integrators (poles at z = 1) exactly.
  // Measured (2026-12-13): orders 9-17 lose the loop (order 14: spectral radius 3.66), 18 and above keep
  // it (0.99724, the full controller's 0.99724): our controller carries the command delay line, which
  // the dissertation's continuous-time one did not.
  TpfOptions o;
  o.loop_delay_steps = 3;
  const TpfAxisDesign d = design_tpf_axis(*axis_, gain_->K, o);
  const numerics::StateSpace full = to_state_space(d);
  ASSERT_EQ(full.states(), 30);
  const numerics::StateSpace reduced = numerics::balanced_reduction_unstable(full, 18);
  EXPECT_EQ(reduced.states(), 18);
  const Eigen::VectorXcd ev = reduced.A.eigenvalues();
  int at_one = 0;
  for (const auto& z : ev) at_one += std::abs(z - 1.0) < 1e-9 ? 1 : 0;
  EXPECT_EQ(at_one, 2);
  const double rho_full = closed_loop_spectral_radius(*full_, replicate_axes(full), 3);
  const double rho_reduced = closed_loop_spectral_radius(*full_, replicate_axes(reduced), 3);
  RecordProperty("rho_reduced_L3", std::to_string(rho_reduced));
  EXPECT_LT(rho_full, 1.0);
  EXPECT_LT(rho_reduced, 1.0) << "the reduced controller must still levitate at L = 3";
  EXPECT_NEAR(rho_reduced, rho_full, 1e-4);
  EXPECT_GT(
      closed_loop_spectral_radius(*full_, replicate_axes(numerics::balanced_reduction_unstable(full, 14)), 3),
      1.0);
  EXPECT_THROW((void)numerics::balanced_reduction_unstable(full, 1), std::invalid_argument);  // 2 integrators
}

TEST_F(TpfControllerTest, UntrustedSamplesNeverReachTheActuator) {
  TpfOptions o;
  o.loop_delay_steps = 8;
  auto c = running(o);
  ControllerInput in;
  in.sensor_V.size = 4;
  ControllerOutput out;
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        1e9};
  for (int k = 0; k < 300; ++k) {
    for (std::size_t i = 0; i < 4; ++i) in.sensor_V[i] = k % 3 == 0 ? bad[(k / 3) % 3] : 0.05;
    c->update(in, out);
    EXPECT_EQ(out.input_rejected, k % 3 == 0);
    for (std::size_t i = 0; i < 4; ++i) {
      ASSERT_TRUE(std::isfinite(out.command_V[i]));
      ASSERT_LE(std::abs(out.command_V[i]), 10.0);
    }
  }
}

TEST_F(TpfControllerTest, BadOptionsNameTheField) {
  TpfOptions o;
  o.notch_hz = 7000.0;
  try {
    (void)design_tpf_axis(*axis_, gain_->K, o);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("controller.notch_hz = 7000"), std::string::npos) << e.what();
  }
  o = TpfOptions{};
  o.process_noise = -1.0;
  EXPECT_THROW((void)design_tpf_axis(*axis_, gain_->K, o), ConfigError);
  o = TpfOptions{};
  o.disturbance_noise = std::nan("");
  EXPECT_THROW((void)design_tpf_axis(*axis_, gain_->K, o), ConfigError);
  o = TpfOptions{};
  o.loop_delay_steps = 0;
  EXPECT_THROW((void)design_tpf_axis(*axis_, gain_->K, o), ConfigError);
  EXPECT_THROW((void)design_tpf_axis(*axis_, Eigen::MatrixXd::Zero(2, 3), TpfOptions{}), ConfigError);
  EXPECT_THROW((void)load_tpf_gain("configs/rigs/no_such.mat"), ConfigError);
}

}  // namespace
}  // namespace amb::control
