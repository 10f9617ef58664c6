// The unbalance regulator (Lemma 4.2.2, sections 4.2 and 5.2) on the flexible rotor: the design's regulator
// equations, the regulation on the model it was designed on (the regulated output's 1X goes to zero after the
// switch), the switch, real-time safety and the errors.
#include "core/control/regulator_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/design/unbalance_regulator.hpp"
#include "core/numerics/discretize.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/util/error.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::control {
namespace {

constexpr double kTs = 1.0 / 12000.0;
constexpr double k6000rpm = 6000.0 * 2.0 * std::numbers::pi / 60.0;

class RegulatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    models_ =
        new rotor::RotorModels(rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml")));
    gain_ = new TpfGain(load_tpf_gain("configs/controllers/rotor_tpf_axis.mat"));
  }
  static void TearDownTestSuite() {
    delete models_;
    delete gain_;
  }
  static UnbalanceRegulatorOptions options(
      RegulatorTarget target, int L, TpfOptions::Predictor predictor = TpfOptions::Predictor::kTruncated) {
    UnbalanceRegulatorOptions o;
    o.target = target;
    o.design_speed_rad_s = k6000rpm;
    o.loop_delay_steps = L;
    o.predictor = predictor;
    o.on_at_s = 0.4;
    o.ramp_s = 0.05;
    return o;
  }

  /// The regulated output's largest magnitude over [t0, t1), closed around the sampled model the regulator
  /// was designed on (no model error), with two unbalance forces of `force_N` at the bearings.
  struct Run {
    double before = 0.0, after = 0.0;  // max |e| over 0.3..0.4 s and over 0.9..1.0 s, any channel
    double max_sensor_V = 0.0;
  };
  static Run run_on_design_model(const UnbalanceRegulatorResult& r, double force_N) {
    const RegulatorDesign& d = r.design;
    RegulatorController c(d, 4, 10.0, 10.0);
    c.configure();
    c.activate();
    const auto n = d.Phi.rows();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n), w(4);
    w << force_N, 0.0, 0.0, force_N;  // the two planes 90 degrees apart
    Eigen::MatrixXd in_flight = Eigen::MatrixXd::Zero(4, d.L);
    int head = 0;
    Run out;
    ControllerInput in;
    ControllerOutput o;
    in.sensor_V.size = 4;
    for (std::int64_t k = 0; k < 12000; ++k) {
      const Eigen::VectorXd y = d.C * x;
      for (int i = 0; i < 4; ++i) in.sensor_V[static_cast<std::size_t>(i)] = y[i];
      in.step = k;
      c.update(in, o);
      const Eigen::VectorXd u_applied = in_flight.col(head);
      const Eigen::VectorXd e = r.Ce * x + r.De * u_applied;
      const double t = k * kTs;
      if (t >= 0.3 && t < 0.4) out.before = std::max(out.before, e.cwiseAbs().maxCoeff());
      if (t >= 0.9) out.after = std::max(out.after, e.cwiseAbs().maxCoeff());
      out.max_sensor_V = std::max(out.max_sensor_V, y.cwiseAbs().maxCoeff());
      x = d.Phi * x + d.Gamma * u_applied + d.Pd * w;
      w = d.Sd * w;
      for (int i = 0; i < 4; ++i) in_flight(i, head) = o.command_V[static_cast<std::size_t>(i)];
      head = (head + 1) % d.L;
    }
    return out;
  }
  static rotor::RotorModels* models_;
  static TpfGain* gain_;
};
rotor::RotorModels* RegulatorTest::models_ = nullptr;
TpfGain* RegulatorTest::gain_ = nullptr;

TEST_F(RegulatorTest, RegulatorEquationsHoldOnTheTwoAxisModelAtSpeed) {
  for (auto target : {RegulatorTarget::kDisplacement, RegulatorTarget::kForce}) {
    const auto r = design_unbalance_regulator(*models_, gain_->K, options(target, 6));
    const RegulatorDesign& d = r.design;
    // (4.13) sampled: Pi Sd = Phi Pi + Gamma Gam + Pd, 0 = Ce Pi + De Gam.
    // Each residual against the size of the terms it is made of.
    const double a = (d.Pi * d.Sd - d.Phi * d.Pi - d.Gamma * d.Gam - d.Pd).norm() /
                     (d.Pi.norm() * d.Sd.norm() + d.Phi.norm() * d.Pi.norm() + d.Gamma.norm() * d.Gam.norm() +
                      d.Pd.norm());
    const double b =
        (r.Ce * d.Pi + r.De * d.Gam).norm() / (r.Ce.norm() * d.Pi.norm() + r.De.norm() * d.Gam.norm());
    EXPECT_LT(a, 1e-9) << to_string(target);
    EXPECT_LT(b, 1e-9) << to_string(target);
    EXPECT_LT(r.residual, 1e-9);
    EXPECT_LT(r.observer_spectral_radius, 1.0);
    // The gyroscopic term at 6000 rpm couples the axes: the x-force of a plane moves the y sensors too.
    EXPECT_GT((d.CPi.row(1)).cwiseAbs().maxCoeff(), 0.0);
    // The exosystem is the forward whirl (5.9) sampled: a rotation by W Ts.
    EXPECT_NEAR(d.Sd(1, 0), std::sin(k6000rpm * kTs), 1e-12);
    EXPECT_NEAR(d.Sd(0, 0), std::cos(k6000rpm * kTs), 1e-12);
  }
}

TEST_F(RegulatorTest, DisplacementGoesToZeroOnTheDesignModel) {
  const auto r = design_unbalance_regulator(*models_, gain_->K, options(RegulatorTarget::kDisplacement, 6));
  const Run run = run_on_design_model(r, 7.9);
  EXPECT_GT(run.before, 1e-3);  // volts: the unbalance response before the switch
  EXPECT_LT(run.after, 1e-3 * run.before) << "before " << run.before << " after " << run.after;
}

TEST_F(RegulatorTest, ForceGoesToZeroOnTheDesignModel) {
  const auto r = design_unbalance_regulator(*models_, gain_->K, options(RegulatorTarget::kForce, 6));
  const Run run = run_on_design_model(r, 7.9);
  EXPECT_GT(run.before, 1.0);  // newtons
  EXPECT_LT(run.after, 1e-2 * run.before) << "before " << run.before << " after " << run.after;
}

TEST_F(RegulatorTest, FullPredictorRegulatesThroughTwentySamples) {
  auto o = options(RegulatorTarget::kForce, 20, TpfOptions::Predictor::kFull);
  o.integral_gain = 0.0;
  const auto r = design_unbalance_regulator(*models_, gain_->K, o);
  ASSERT_EQ(r.design.Kb.cols(), 20 * 4);
  const Run run = run_on_design_model(r, 7.9);
  EXPECT_LT(run.after, 1e-2 * run.before) << "before " << run.before << " after " << run.after;
}

TEST_F(RegulatorTest, SwitchIsOffBeforeOnAtAndRampsToOne) {
  const auto r = design_unbalance_regulator(*models_, gain_->K, options(RegulatorTarget::kForce, 6));
  const RegulatorDesign& d = r.design;
  EXPECT_EQ(d.on_step, 4800);
  EXPECT_EQ(d.ramp_steps, 600);
  EXPECT_EQ(regulator_switch(d, 4799), 0.0);
  EXPECT_GT(regulator_switch(d, 4800), 0.0);
  EXPECT_NEAR(regulator_switch(d, 4800 + 299), 0.5, 1e-12);
  EXPECT_EQ(regulator_switch(d, 5400), 1.0);
}

TEST_F(RegulatorTest, UpdateDoesNotAllocate) {
  for (auto predictor : {TpfOptions::Predictor::kTruncated, TpfOptions::Predictor::kFull}) {
    const auto r =
        design_unbalance_regulator(*models_, gain_->K, options(RegulatorTarget::kForce, 8, predictor));
    RegulatorController c(r.design, 4, 10.0, 10.0);
    c.configure();
    c.activate();
    ControllerInput in;
    ControllerOutput out;
    in.sensor_V.size = 4;
    in.applied_command_V.size = 4;
    test::AllocationCounter counter;
    for (std::int64_t k = 4700; k < 5000; ++k) {  // across the switch
      in.step = k;
      for (std::size_t i = 0; i < 4; ++i) {
        in.sensor_V[i] = 1e-3 * std::sin(0.01 * static_cast<double>(k + static_cast<std::int64_t>(i)));
        in.applied_command_V[i] = k % 7 == 0 ? 0.01 : out.command_V[i];
      }
      in.sensor_V[2] = k % 11 == 0 ? std::numeric_limits<double>::quiet_NaN() : in.sensor_V[2];
      c.update(in, out);
    }
    EXPECT_EQ(counter.count(), 0u);
  }
}

TEST_F(RegulatorTest, BadOptionsNameTheKey) {
  auto o = options(RegulatorTarget::kForce, 6);
  o.design_speed_rad_s = 0.0;
  try {
    (void)design_unbalance_regulator(*models_, gain_->K, o);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("controller.regulator.design_speed_rpm = 0"), std::string::npos)
        << e.what();
  }
  try {
    (void)parse_regulator_target("vibration");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("controller.regulator.target = \"vibration\""), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace amb::control
