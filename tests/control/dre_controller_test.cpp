// The differential regulator (section 4.3) on the flexible rotor and the beam: the normal form and its
// errors, K_r by the gradient method, the online DRE held to an independent integration and to (4.23),
// the regulation at varying speed on the design model, real-time safety.
#include "core/control/dre_controller.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <numbers>

#include "core/config/toml_reader.hpp"
#include "core/design/beam_design.hpp"
#include "core/design/dre_regulator.hpp"
#include "core/rig/beam_rig.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/util/error.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::control {
namespace {

using Eigen::MatrixXd;
constexpr double kTs = 1.0 / 12000.0;
constexpr double kRpm = 2.0 * std::numbers::pi / 60.0;

template <typename Fn>
void expect_config_error(Fn fn, const std::string& part) {
  try {
    fn();
    ADD_FAILURE() << "expected a ConfigError containing '" << part << "'";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

/// A controller of design d, configured and active, after `steps` updates at the speed speed_rpm(k) with
/// the sensors at 0.
template <typename SpeedRpm>
std::unique_ptr<DreRegulatorController> driven(const DreDesign& d, std::int64_t steps, SpeedRpm speed_rpm) {
  auto c = std::make_unique<DreRegulatorController>(d, 4, 10.0, 10.0);
  c->configure();
  c->activate();
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 4;
  for (std::int64_t k = 0; k < steps; ++k) {
    in.step = k;
    in.speed_rad_s = speed_rpm(k) * kRpm;
    c->update(in, out);
  }
  return c;
}

/// Allocations in 200 updates along a ramp from 2000 rpm, the regulator's term on from the first sample.
long allocations_in_updates(DreDesign d) {
  d.on_step = 0;
  DreRegulatorController c(d, 4, 10.0, 10.0);
  c.configure();
  c.activate();
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 4;
  in.applied_command_V.size = 4;
  for (int i = 0; i < 4; ++i) in.sensor_V[static_cast<std::size_t>(i)] = 0.01 * i;
  test::AllocationCounter counter;
  for (std::int64_t k = 0; k < 200; ++k) {
    in.step = k;
    in.speed_rad_s = (2000.0 + 10.0 * k) * kRpm;
    c.update(in, out);
  }
  return counter.count();
}

class DreTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    models_ =
        new rotor::RotorModels(rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml")));
    gain_ = new TpfGain(load_tpf_gain("configs/controllers/rotor_tpf_axis.mat"));
    result_ = new DreRegulatorResult(design_dre_unbalance_regulator(*models_, gain_->K, options()));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete models_;
    delete gain_;
  }
  static DreRegulatorOptions options(DreMethod method = DreMethod::kDre) {
    DreRegulatorOptions o;
    o.base.target = RegulatorTarget::kForce;
    o.base.design_speed_rad_s = 4000.0 * kRpm;
    o.base.loop_delay_steps = 3;
    o.base.on_at_s = 0.2;
    o.base.ramp_s = 0.05;
    o.method = method;
    o.min_speed_rad_s = 1000.0 * kRpm;
    o.max_speed_rad_s = 7500.0 * kRpm;
    o.schedule_points = 8;
    o.table_step_rad_s = 500.0 * kRpm;
    // DRE_DECAY=<rad/s> sets min_decay_rad_s (the README quotes a run with 1).
    if (const char* v = std::getenv("DRE_DECAY")) o.min_decay_rad_s = std::atof(v);
    return o;
  }
  static rotor::RotorModels* models_;
  static TpfGain* gain_;
  static DreRegulatorResult* result_;
};
rotor::RotorModels* DreTest::models_ = nullptr;
TpfGain* DreTest::gain_ = nullptr;
DreRegulatorResult* DreTest::result_ = nullptr;

TEST_F(DreTest, NormalFormOfTheForceTargetAndTheStabilizedZeroDynamics) {
  const DreRegulatorResult& r = *result_;
  const DreNormalForm& nf = r.normal_form;
  const long n = r.problem.plant.states();
  for (int ri : nf.relative_degree) EXPECT_EQ(ri, 0);
  EXPECT_EQ(nf.zero_dynamics(), n);
  // With the AMB forces regulated the zero dynamics are the free rotor: its rigid-body modes (zeros) are
  // anti-stable.
  EXPECT_EQ(nf.anti_stable, 8);  // 4 rigid-body degrees of freedom, 2 states each
  // Tx maps the zero dynamics: Gamma = Tx (A - B De^{-1} Ce) Tx^{-1}, block diagonal by the split.
  const MatrixXd& A = r.problem.plant.A;
  const MatrixXd& B = r.problem.plant.B;
  const MatrixXd Dinv = r.problem.De.inverse();
  const MatrixXd Gam = nf.Tx * (A - B * Dinv * r.problem.Ce) * nf.Tx.inverse();
  EXPECT_LT((Gam - nf.Gamma).norm() / A.norm(), 1e-8);
  const long k = nf.anti_stable;
  // anti-stable: real parts >= 0 up to the split's boundary (-1e-8 of the matrix's norm)
  EXPECT_GE(nf.Gamma.topLeftCorner(k, k).eigenvalues().real().minCoeff(), -1e-8 * Gam.norm());
  EXPECT_LT(nf.Gamma.bottomRightCorner(n - k, n - k).eigenvalues().real().maxCoeff(), 0.0);
  EXPECT_LT(nf.Gamma.topRightCorner(k, n - k).norm(), 1e-9 * A.norm());
  // K_r: the mirrored poles placed, J1 lowered by the gradient method, F Hurwitz.
  EXPECT_GT(r.kr.iterations, 0);
  EXPECT_LT(r.kr.J1, r.kr.J1_start);
  const Eigen::VectorXcd fa = (nf.Gamma.topLeftCorner(k, k) + nf.Lambda.topRows(k) * r.kr.K).eigenvalues();
  const Eigen::VectorXcd want = r.desired_poles.eigenvalues();
  for (long i = 0; i < k; ++i) {
    EXPECT_LT((want.array() - fa[i]).abs().minCoeff(), 1e-6 * std::max(1.0, std::abs(fa[i])));
  }
  EXPECT_LT(r.F.eigenvalues().real().maxCoeff(), 0.0);
  std::printf(
      "anti-stable %d, J1 %.4e -> %.4e in %d iterations, gradient %.2e, worst observer %.6f, modes %.2e\n",
      nf.anti_stable, r.kr.J1_start, r.kr.J1, r.kr.iterations, r.kr.gradient, r.worst_observer_radius,
      r.mode_conditioning);
}

/// Pi(t) of the online DRE (the controller's exponential step) against a fine RK4 of (4.23a) in the
/// plant's own coordinates with R = De^{-1} (K_r Tx Pi - Ce Pi) ((4.32b) with K_r), along a sweep.
TEST_F(DreTest, OnlineDreFollowsAnIndependentIntegrationAndSatisfiesTheDre) {
  const DreRegulatorResult& r = *result_;
  DreRegulatorController c(r.design, 4, 10.0, 10.0);
  c.configure();
  c.activate();
  const MatrixXd& A = r.problem.plant.A;
  const MatrixXd& B = r.problem.plant.B;
  const MatrixXd& P = r.problem.P;
  const MatrixXd S1 = r.problem.S / (4000.0 * kRpm);
  // R = De^{-1} (K_r Tx Pi - Ce Pi): the residual of (4.23b) is K_r beta.
  const MatrixXd RPi = r.problem.De.inverse() * (r.K_r * r.normal_form.Tx - r.problem.Ce);
  const double rate = 6500.0 * kRpm / 0.5;  // 1000 -> 7500 rpm in 0.5 s: 13000 rpm/s
  auto speed = [&](double t) { return 1000.0 * kRpm + rate * t; };
  const Eigen::VectorXcd ev = (A + B * RPi).eigenvalues();
  const int sub = static_cast<int>(std::ceil(kTs * ev.cwiseAbs().maxCoeff() / 0.5)) + 1;
  const double h = kTs / sub;
  auto deriv = [&](const MatrixXd& Pi, double t) -> MatrixXd {
    return A * Pi + B * (RPi * Pi) + P - Pi * (speed(t) * S1);
  };
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 4;
  for (int i = 0; i < 4; ++i) in.sensor_V[static_cast<std::size_t>(i)] = 0.0;
  in.step = 0;
  in.speed_rad_s = speed(0.0);
  c.update(in, out);
  MatrixXd Pi_ref = c.Pi(), Pi_prev = c.Pi();
  double worst_ref = 0.0, worst_dre = 0.0, worst_res = 0.0;
  MatrixXd Pi_k = c.Pi(), R_k = c.R();
  for (std::int64_t k = 1; k <= 6000; ++k) {
    const double t0 = (k - 1) * kTs;
    for (int i = 0; i < sub; ++i) {
      const double t = t0 + i * h;
      const MatrixXd k1 = deriv(Pi_ref, t), k2 = deriv(Pi_ref + 0.5 * h * k1, t + 0.5 * h),
                     k3 = deriv(Pi_ref + 0.5 * h * k2, t + 0.5 * h), k4 = deriv(Pi_ref + h * k3, t + h);
      Pi_ref += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    in.step = k;
    in.speed_rad_s = speed(k * kTs);
    c.update(in, out);
    const MatrixXd Pi_next = c.Pi();
    worst_ref = std::max(worst_ref, (Pi_next - Pi_ref).norm() / Pi_ref.norm());
    if (k >= 2) {
      // (4.23a) at t_{k-1} by central differences.
      const MatrixXd dPi = (Pi_next - Pi_prev) / (2.0 * kTs);
      const double w = speed((k - 1) * kTs);
      const MatrixXd res = dPi + Pi_k * (w * S1) - A * Pi_k - B * R_k - P;
      worst_dre = std::max(worst_dre, res.norm() / ((A * Pi_k).norm() + P.norm()));
      // (4.23b)'s residual is K_r Pi_beta.
      const MatrixXd e = r.K_r * r.normal_form.Tx * Pi_next;
      worst_res = std::max(worst_res, (c.residual() - e).norm() / std::max(1e-300, e.norm()));
    }
    Pi_prev = Pi_k;
    Pi_k = Pi_next;
    R_k = c.R();
  }
  std::printf("substeps %d: worst |Pi - Pi_rk4| %.2e, (4.23a) %.2e, (4.23b) %.2e\n", sub, worst_ref,
              worst_dre, worst_res);
  EXPECT_LT(worst_ref, 1e-3);
  EXPECT_LT(worst_dre, 1e-3);
  EXPECT_LT(worst_res, 1e-9);
}

/// The sampled design model closed by the regulator, its unbalance forces rotating at the speed of a sweep
/// (from_rpm until 0.3 s, to_rpm from 0.7 s, linear between): the largest regulated output |Ce x + De u|
/// (the AMB forces, N) and control voltage over 0.3-0.8 s, with the regulator on (from 0.05 s) or off.
struct Swept {
  double force_N = 0.0, voltage_V = 0.0;
};
Swept swept(const DreRegulatorResult& r, DreMethod method, bool on, double from_rpm, double to_rpm) {
  DreDesign d = r.design;
  d.method = method;
  d.table_step_rad_s = 500.0 * kRpm;
  d.on_step = on ? 600 : (1 << 30);
  DreRegulatorController c(d, 4, 1e3, 1e3);
  c.configure();
  c.activate();
  const long n = d.Phi.rows();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n), w(4);
  w << 5.0, 0.0, 0.0, 5.0;
  Eigen::MatrixXd in_flight = Eigen::MatrixXd::Zero(4, d.L);
  int head = 0;
  ControllerInput in;
  ControllerOutput o;
  in.sensor_V.size = 4;
  Swept out;
  for (std::int64_t k = 0; k < 9600; ++k) {
    const double t = k * kTs;
    const double omega = (from_rpm + (to_rpm - from_rpm) * std::clamp((t - 0.3) / 0.4, 0.0, 1.0)) * kRpm;
    const Eigen::VectorXd y = d.C * x;
    for (int i = 0; i < 4; ++i) in.sensor_V[static_cast<std::size_t>(i)] = y[i];
    in.step = k;
    in.speed_rad_s = omega;
    c.update(in, o);
    const Eigen::VectorXd u = in_flight.col(head);
    if (t >= 0.3) {
      out.force_N = std::max(out.force_N, (r.problem.Ce * x + r.problem.De * u).cwiseAbs().maxCoeff());
      out.voltage_V = std::max(out.voltage_V, u.cwiseAbs().maxCoeff());
    }
    x = d.Phi * x + d.Gamma * u + (d.Pd0 + omega * d.Pd1 + omega * omega * d.Pd2) * w;
    const double cs = std::cos(omega * kTs), sn = std::sin(omega * kTs);
    for (int j = 0; j < 2; ++j) {
      const double a = w[2 * j], b = w[2 * j + 1];
      w[2 * j] = cs * a - sn * b;
      w[2 * j + 1] = sn * a + cs * b;
    }
    for (int i = 0; i < 4; ++i) in_flight(i, head) = o.command_V[static_cast<std::size_t>(i)];
    head = (head + 1) % d.L;
  }
  return out;
}

TEST_F(DreTest, RegulatesTheForceDuringASweepOnTheDesignModel) {
  // 3000 -> 6000 rpm in 0.4 s (7500 rpm/s).
  const Swept off = swept(*result_, DreMethod::kDre, false, 3000.0, 6000.0);
  for (DreMethod m : {DreMethod::kDre, DreMethod::kFrozen, DreMethod::kTable}) {
    const Swept on = swept(*result_, m, true, 3000.0, 6000.0);
    std::printf("design model, 3000 -> 6000 rpm, %s: force %.3f N (off %.3f), voltage %.4f V (off %.4f)\n",
                to_string(m), on.force_N, off.force_N, on.voltage_V, off.voltage_V);
    if (m != DreMethod::kTable) {
      EXPECT_LT(on.force_N, 0.15 * off.force_N) << to_string(m);
      EXPECT_LT(on.voltage_V, 0.6 * off.voltage_V) << to_string(m);
    }
  }
}

TEST_F(DreTest, UpdateAllocatesNothing) {
  for (DreMethod m : {DreMethod::kDre, DreMethod::kFrozen, DreMethod::kTable}) {
    DreDesign d = result_->design;
    d.method = m;
    d.table_step_rad_s = 500.0 * kRpm;
    EXPECT_EQ(allocations_in_updates(d), 0) << to_string(m);
  }
}

TEST_F(DreTest, FrozenAndTableSolveTheConstantSpeedEquation) {
  // At a constant speed on a table node every method settles on the same Pi: the Sylvester solution.
  Eigen::MatrixXd Pi[3];
  int i = 0;
  for (DreMethod m : {DreMethod::kDre, DreMethod::kFrozen, DreMethod::kTable}) {
    DreDesign d = result_->design;
    d.method = m;
    d.table_step_rad_s = 500.0 * kRpm;
    Pi[i++] = driven(d, 12000, [](std::int64_t k) { return k < 10 ? 3000.0 : 5000.0; })->Pi();
  }
  EXPECT_LT((Pi[0] - Pi[1]).norm() / Pi[1].norm(), 1e-4);  // the lightly damped stable modes still settling
  EXPECT_LT((Pi[2] - Pi[1]).norm() / Pi[1].norm(), 1e-12);
}

TEST(DreNormalForm, TheBeamHasRelativeDegreeTwoAndNoZeroDynamics) {
  const auto beam = plant::parse_beam_parameters(config::parse_file("configs/rigs/beam.toml"), "beam.toml");
  DreRegulatorOptions o;
  o.base.target = RegulatorTarget::kDisplacement;
  o.base.design_speed_rad_s = 685.0 * kRpm;
  o.base.loop_delay_steps = 4;
  o.base.sample_time_s = 1.0 / 2000.0;
  o.base.predictor = TpfOptions::Predictor::kFull;
  o.base.disturbance_noise = 1e-6;
  o.base.integral_gain = 0.0;
  o.base.notch_hz = 0.0;
  o.min_speed_rad_s = 100.0 * kRpm;
  o.max_speed_rad_s = 1200.0 * kRpm;
  const DreRegulatorResult r = design_dre_beam_regulator(beam, o);
  ASSERT_EQ(r.normal_form.relative_degree.size(), 1u);
  EXPECT_EQ(r.normal_form.relative_degree[0], r.problem.plant.states());
  EXPECT_EQ(r.normal_form.zero_dynamics(), 0);
  // No zero dynamics: Pi = 0, R cancels the torque where it enters: B R + P = 0 in the derivative row.
  const MatrixXd BR = r.problem.plant.B * r.design.R0 + r.problem.P;
  EXPECT_LT(BR.norm(), 1e-9 * r.problem.P.norm());
}

TEST(DreNormalForm, AssumptionsThatFailSayWhich) {
  MatrixXd A(3, 3), B(3, 1), P(3, 2);
  A << 0, 1, 0, 0, 0, 1, 2, -1, -3;
  B << 0, 0, 1;
  P << 0, 0, 0, 0, 1, 0;
  // No relative degree: an output the input never reaches.
  MatrixXd Au = A;
  Au.row(0).setZero();
  Au.col(0).setZero();
  Au(0, 0) = -1.0;  // state 0 decoupled from the rest
  expect_config_error(
      [&] { dre_normal_form(Au, B, (MatrixXd(1, 3) << 1, 0, 0).finished(), MatrixXd::Zero(1, 1), P); },
      "no relative degree");
  // Rank deficiency: two outputs, one input path (p = m = 2, Psi of rank 1).
  MatrixXd B2(3, 2);
  B2 << 0, 0, 0, 0, 1, 2;
  MatrixXd C2(2, 3);
  C2 << 1, 0, 0, 2, 0, 0;
  expect_config_error([&] { dre_normal_form(A, B2, C2, MatrixXd::Zero(2, 2), MatrixXd::Zero(3, 2)); },
                      "rank");
  // A feedthrough neither invertible nor zero.
  expect_config_error(
      [&] { dre_normal_form(A, B2, C2, (MatrixXd(2, 2) << 1, 0, 0, 0).finished(), MatrixXd::Zero(3, 2)); },
      "neither invertible nor zero");
}

TEST(DreNormalForm, TheExosystemWithinTheRelativeDegreeAndAntiStableZerosAboveDegreeOneSayWhich) {
  // x1' = x2 + w1, x2' = u: the disturbance reaches e = x1 before the input does (T^w would hold S).
  MatrixXd A(2, 2), B(2, 1), P(2, 2), C(1, 2);
  A << 0, 1, 0, 0;
  B << 0, 1;
  P << 1, 0, 0, 0;
  C << 1, 0;
  expect_config_error([&] { dre_normal_form(A, B, C, MatrixXd::Zero(1, 1), P); },
                      "within its relative degree");
  // (s - 1) / (s^3 + 2 s^2 + 2 s + 1): relative degree 2 and a zero at +1, anti-stable zero dynamics.
  OutputRegulatorProblem q;
  q.plant.A = (MatrixXd(3, 3) << 0, 1, 0, 0, 0, 1, -1, -2, -2).finished();
  q.plant.B = (MatrixXd(3, 1) << 0, 0, 1).finished();
  q.plant.C = (MatrixXd(1, 3) << -1, 1, 0).finished();
  q.plant.D = MatrixXd::Zero(1, 1);
  q.P = (MatrixXd(3, 2) << 0, 0, 0, 0, 1, 0).finished();
  q.S = (MatrixXd(2, 2) << 0.0, -100.0, 100.0, 0.0).finished();
  q.Ce = q.plant.C;
  q.De = MatrixXd::Zero(1, 1);
  q.K = MatrixXd::Zero(1, 3);
  DreRegulatorOptions o;
  o.base.design_speed_rad_s = 100.0;
  o.min_speed_rad_s = 50.0;
  o.max_speed_rad_s = 150.0;
  expect_config_error([&] { design_dre_regulator(q, o); }, "relative degree above 1");
}

TEST(DreNormalForm, NoStabilizingKrWhenTheAntiStablePartIsUnreachable) {
  // Relative degree 0 (e = u): the zero dynamics are A itself; its anti-stable mode at +1 is not reachable.
  OutputRegulatorProblem q;
  q.plant.A = (MatrixXd(2, 2) << 1.0, 0.0, 0.0, -2.0).finished();
  q.plant.B = (MatrixXd(2, 1) << 0.0, 1.0).finished();
  q.plant.C = (MatrixXd(1, 2) << 1.0, 1.0).finished();
  q.plant.D = MatrixXd::Zero(1, 1);
  q.P = (MatrixXd(2, 2) << 1.0, 0.0, 1.0, 0.0).finished();
  q.S = (MatrixXd(2, 2) << 0.0, -100.0, 100.0, 0.0).finished();
  q.Ce = MatrixXd::Zero(1, 2);
  q.De = MatrixXd::Identity(1, 1);
  q.K = (MatrixXd(1, 2) << 0.0, -1.0).finished();
  DreRegulatorOptions o;
  o.base.target = RegulatorTarget::kVoltage;
  o.base.design_speed_rad_s = 100.0;
  o.min_speed_rad_s = 50.0;
  o.max_speed_rad_s = 150.0;
  expect_config_error([&] { design_dre_regulator(q, o); }, "no stabilizing K_r");
}

/// The voltage as the regulated output (autobalancing as section 6.1 regulates it) with the anti-stable
/// zero dynamics on their bounded solution (anti_stable = "bounded"): no K_r, and the regulator equations
/// (4.23) of the constant-speed problem solved exactly, where K_r's stabilized solution leaves e = K_r beta.
DreRegulatorResult voltage_design(bool bounded) {
  static const rotor::RotorModels models =
      rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml"));
  static const TpfGain gain = load_tpf_gain("configs/controllers/rotor_tpf_axis.mat");
  DreRegulatorOptions o;
  o.base.target = RegulatorTarget::kVoltage;
  o.base.design_speed_rad_s = 4000.0 * kRpm;
  o.base.loop_delay_steps = 3;
  o.base.on_at_s = 0.05;
  o.base.ramp_s = 0.0;
  o.min_speed_rad_s = 1000.0 * kRpm;
  o.max_speed_rad_s = 7500.0 * kRpm;
  o.schedule_points = 8;
  o.bounded_anti_stable = bounded;
  return design_dre_unbalance_regulator(models, gain.K, o);
}

TEST(DreBounded, SolvesTheRegulatorEquationsExactlyAtConstantSpeed) {
  const DreRegulatorResult bounded = voltage_design(true), stabilized = voltage_design(false);
  const DreNormalForm& nf = bounded.normal_form;
  // e = u: the zero dynamics are the plant itself, its 4 rigid-body modes anti-stable (negative stiffness).
  EXPECT_EQ(nf.anti_stable, 4);
  EXPECT_EQ(bounded.K_r.norm(), 0.0);
  EXPECT_EQ(bounded.kr.iterations, 0);
  ASSERT_EQ(static_cast<long>(bounded.design.bounded.size()), nf.zero_dynamics());
  int flagged = 0;
  for (long i = 0; i < nf.zero_dynamics(); ++i) {
    const bool b = bounded.design.bounded[static_cast<std::size_t>(i)] != 0;
    flagged += b;
    EXPECT_EQ(b, bounded.design.mode[i].real() > 0.0) << "mode " << i;
  }
  EXPECT_EQ(flagged, nf.anti_stable);
  EXPECT_TRUE(stabilized.design.bounded.empty());
  // At the design speed after the DRE settles: A Pi + B R + P = Pi S and e = Ce Pi + De R = 0 (here R = 0).
  const MatrixXd& A = bounded.problem.plant.A;
  const MatrixXd& B = bounded.problem.plant.B;
  const MatrixXd& P = bounded.problem.P;
  const MatrixXd& S = bounded.problem.S;
  double res_e[2] = {0.0, 0.0};
  for (int which = 0; which < 2; ++which) {
    // frozen: the constant-speed solution at once (the DRE's lightly damped stable modes settle slowly).
    DreDesign d = (which == 0 ? bounded : stabilized).design;
    d.method = DreMethod::kFrozen;
    const auto c = driven(d, 20, [](std::int64_t k) { return k < 10 ? 3000.0 : 4000.0; });
    const MatrixXd Pi = c->Pi(), R = c->R();
    const double sylvester = (A * Pi + B * R + P - Pi * S).norm() / ((A * Pi).norm() + P.norm());
    // e in volts per unit of Pi: 0 when the regulation is exact.
    res_e[which] = c->residual().norm() / (Pi.norm() + 1e-300);
    std::printf("%s: (4.23a) %.2e, |e| / |Pi| %.2e\n", which == 0 ? "bounded" : "stabilized", sylvester,
                res_e[which]);
    EXPECT_LT(sylvester, 1e-9);
  }
  EXPECT_LT(res_e[0], 1e-9);            // bounded: exact regulation, e = 0
  EXPECT_GT(res_e[1], 1e3 * res_e[0]);  // K_r's stabilized solution leaves e = K_r beta
}

TEST(DreBounded, RegulatesTheVoltageDuringASweepOnTheDesignModel) {
  const DreRegulatorResult r = voltage_design(true);
  // 3000 -> 6000 rpm in 0.4 s (7500 rpm/s); the voltage is the regulated output.
  const Swept off = swept(r, DreMethod::kDre, false, 3000.0, 6000.0);
  const Swept on = swept(r, DreMethod::kDre, true, 3000.0, 6000.0);
  std::printf("design model, 3000 -> 6000 rpm, bounded voltage: %.4f V (off %.4f)\n", on.voltage_V,
              off.voltage_V);
  EXPECT_LT(on.voltage_V, 0.1 * off.voltage_V);
}

TEST(DreBounded, UpdateAllocatesNothing) {
  EXPECT_EQ(allocations_in_updates(voltage_design(true).design), 0);
}

// feedback = "state" (amb-sim): with ControllerInput::design_truth the law runs on the truth [x; w] in
// place of the observer's estimate (before the switch u = Kx x + Kw0 w, ki = 0 here), without allocating;
// without the flag the same input gives the observer's command.
TEST(DreBounded, StateFeedbackRunsOnTheTruthAndAllocatesNothing) {
  DreDesign d = voltage_design(true).design;
  d.on_step = 1000000;  // sigma = 0: the TPF part alone
  d.ki = 0.0;
  const long n = d.Phi.rows(), s = d.M_grid.front().rows() - n;
  Eigen::VectorXd truth(n + s);
  for (long i = 0; i < n + s; ++i) truth[i] = 1e-5 * std::sin(1.0 + 0.37 * static_cast<double>(i));
  truth.tail(s) *= 1e5;  // 10 um and forces of 1 N
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 4;
  in.applied_command_V.size = 4;
  in.design_truth = {truth.data(), static_cast<std::size_t>(truth.size())};
  const Eigen::VectorXd want = d.Kx * truth.head(n) + d.Kw0_grid.front() * truth.tail(s);
  ASSERT_GT(want.norm(), 1e-3);
  for (bool state : {true, false}) {
    DreDesign ds = d;
    ds.state_feedback = state;
    DreRegulatorController c(ds, 4, 10.0, 10.0);
    c.configure();
    c.activate();
    c.update(in, out);  // speed 0: the first grid speed's gains
    double err = 0.0;
    for (int i = 0; i < 4; ++i)
      err = std::max(err, std::abs(out.command_V[static_cast<std::size_t>(i)] - want[i]));
    if (state) {
      EXPECT_LT(err, 1e-12 * want.norm()) << "state feedback: " << err;
      test::AllocationCounter counter;
      for (std::int64_t k = 1; k < 200; ++k) {
        in.step = k;
        in.speed_rad_s = (2000.0 + 10.0 * static_cast<double>(k)) * kRpm;
        c.update(in, out);
      }
      EXPECT_EQ(counter.count(), 0);
      in.step = 0;
      in.speed_rad_s = 0.0;
    } else {
      EXPECT_GT(err, 1e-3 * want.norm()) << "output feedback must not see the truth";
    }
  }
}

}  // namespace
}  // namespace amb::control
