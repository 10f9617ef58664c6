// The rotor PlantBackend: CVODE against the exact ZOH discretisation of the linear 92-state model,
// touchdown of an uncontrolled rotor, command sanitising, and no allocation in step().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "core/numerics/discretize.hpp"
#include "core/numerics/state_space.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/backend/rotor_backend.hpp"
#include "tests/backend/rotor_pd_loop.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::rotor {
namespace {

const RotorRigConfig& rig() {
  static const RotorRigConfig r = load_rotor_rig("configs/rigs/rotor.toml");
  return r;
}

using test::PdLoop;

TEST(RotorBackendTest, PdLoopStabilisesTheFullModel) {
  const RotorModels models = build_rotor_models(rig());
  const numerics::StateSpace full = full_model(models, 3000.0 * std::numbers::pi / 30.0);
  const double ts = 1.0 / 12000.0;
  const numerics::Discretized d = numerics::c2d_zoh(full.A, full.B, ts);
  const PdLoop pd;
  const int n = full.states();
  // Closed loop in [x; y_prev]: u = -(kp + kd/ts) C x + (kd/ts) y_prev.
  Eigen::MatrixXd Acl = Eigen::MatrixXd::Zero(n + 4, n + 4);
  Acl.topLeftCorner(n, n) = d.Ad - (pd.kp + pd.kd_s / ts) * d.Bd * full.C;
  Acl.topRightCorner(n, 4) = (pd.kd_s / ts) * d.Bd;
  Acl.bottomLeftCorner(4, n) = full.C;
  EXPECT_TRUE(numerics::is_schur(Acl)) << "spectral radius " << numerics::spectral_radius(Acl);
}

// CVODE (tight tolerances) against x[k+1] = Ad x[k] + Bd u[k] for one second of levitation with the PD
// loop closed, a 50 um initial offset at the NDE bearing, a 0.1 V, 17 Hz excitation on NDEX, gravity,
// and the gyroscopic coupling at 3000 rpm: the sensor signals agree to 1e-6 of their peak.
TEST(RotorBackendTest, CvodeAgreesWithExactDiscretisation) {
  RotorScenario sc;
  sc.force_law = ForceLaw::kLinear;
  sc.touchdown = false;
  sc.speed = plant::SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
  sc.initial_nde_x_m = 50e-6;
  sc.rel_tol = 1e-10;
  sc.abs_tol_displacement_m = 1e-14;
  RotorScenario se = sc;
  se.integrator = IntegratorKind::kExact;
  auto cv = make_rotor_backend(rig(), sc);
  auto ex = make_rotor_backend(rig(), se);
  cv->configure();
  ex->configure();
  PdLoop pc, pe;
  plant::Measurement mc, me;
  double peak = 0.0, worst = 0.0;
  const int steps = 12000;
  for (int k = 0; k < steps; ++k) {
    cv->measure(mc);
    ex->measure(me);
    for (int c = 0; c < 4; ++c) {
      peak = std::max(peak, std::abs(me.sensor_V[c]));
      worst = std::max(worst, std::abs(mc.sensor_V[c] - me.sensor_V[c]));
    }
    const double exc = 0.1 * std::sin(2 * std::numbers::pi * 17.0 * k / 12000.0);
    ASSERT_EQ(cv->step(pc.update(mc, exc)), plant::StepStatus::kOk) << "step " << k;
    ASSERT_EQ(ex->step(pe.update(me, exc)), plant::StepStatus::kOk);
  }
  std::printf("peak sensor %.6g V, worst difference %.3g V (relative %.3g)\n", peak, worst, worst / peak);
  EXPECT_GT(peak, 0.05);  // non-trivial response
  EXPECT_LT(worst / peak, 1e-6);
  // Bounded (the closed loop is Schur, test above); this soft PD lets gravity sag the rotor by a few
  // hundred um, which the linear model without touchdown bearings allows.
  EXPECT_LT(peak, 5.0);
}

TEST(RotorBackendTest, UncontrolledRotorLandsOnTouchdownBearings) {
  RotorScenario sc;  // nonlinear force law, touchdown on, gravity
  sc.speed = plant::SpeedProfile::constant(1000.0 * std::numbers::pi / 30.0);
  auto b = make_rotor_backend(rig(), sc);
  b->configure();
  ChannelVector zero;
  zero.size = 4;
  plant::Truth t;
  double max_r = 0.0;
  bool contact_seen = false;
  for (int k = 0; k < 2400; ++k) {  // 0.2 s
    ASSERT_EQ(b->step(zero), plant::StepStatus::kOk) << "step " << k;
    b->truth(t);
    contact_seen = contact_seen || t.contact;
    for (int p = 0; p < 2; ++p) {
      max_r =
          std::max(max_r, std::hypot(t.displacement_bearing_m[2 * p], t.displacement_bearing_m[2 * p + 1]));
    }
  }
  std::printf("touchdown events %u, max radial displacement %.1f um\n", t.touchdown_events, max_r * 1e6);
  EXPECT_TRUE(contact_seen);
  EXPECT_GE(t.touchdown_events, 1u);
  EXPECT_GT(max_r, b->info().clearance_m);
  EXPECT_LT(max_r, b->info().clearance_m + 50e-6);
}

TEST(RotorBackendTest, CommandsAreSanitised) {
  RotorScenario sc;
  sc.touchdown = false;
  sc.force_law = ForceLaw::kLinear;
  sc.gravity_m_s2 = 0.0;
  auto b = make_rotor_backend(rig(), sc);
  b->configure();
  ChannelVector u;
  u.size = 4;
  u[0] = std::numeric_limits<double>::quiet_NaN();
  u[1] = std::numeric_limits<double>::infinity();
  u[2] = 1e6;
  u[3] = -1e6;
  ASSERT_EQ(b->step(u), plant::StepStatus::kOk);
  plant::Measurement m;
  b->measure(m);
  EXPECT_TRUE(m.saturated);
  plant::Truth t;
  b->truth(t);
  for (int c = 0; c < 4; ++c) EXPECT_TRUE(std::isfinite(t.current_A[c]));
  // The saturated DE channels drive the amplifiers with +-10 V; NDE channels got 0 V: no current.
  EXPECT_EQ(t.current_A[0], 0.0);
  EXPECT_GT(t.current_A[2], 0.0);
  EXPECT_LT(t.current_A[3], 0.0);
  EXPECT_EQ(b->info().sensor_channels.size(), 4u);
  EXPECT_EQ(b->info().sensor_channels[1], "NDEY");
  EXPECT_NEAR(b->info().sample_time_s, 1.0 / 12000.0, 1e-15);
}

TEST(RotorBackendTest, StepDoesNotAllocate) {
  RotorScenario sc;  // the full nonlinear plant with unbalance and touchdown
  sc.speed = plant::SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
  sc.unbalance.push_back({0.4, 1e-4, 0.0});
  auto b = make_rotor_backend(rig(), sc);
  b->configure();
  PdLoop pd;
  plant::Measurement m;
  plant::Truth t;
  for (int k = 0; k < 50; ++k) {
    b->measure(m);
    b->step(pd.update(m, 0.0));
  }
  test::AllocationCounter counter;
  for (int k = 0; k < 200; ++k) {
    b->measure(m);
    const ChannelVector u = pd.update(m, 0.0);
    b->step(u);
    b->truth(t);
  }
  EXPECT_EQ(counter.count(), 0u);
  RotorScenario se;
  se.force_law = ForceLaw::kLinear;
  se.touchdown = false;
  se.integrator = IntegratorKind::kExact;
  auto e = make_rotor_backend(rig(), se);
  e->configure();
  test::AllocationCounter counter2;
  for (int k = 0; k < 100; ++k) {
    e->measure(m);
    e->step(pd.update(m, 0.0));
  }
  EXPECT_EQ(counter2.count(), 0u);
}

TEST(RotorBackendTest, ExactIntegratorRejectsNonlinearScenario) {
  RotorScenario se;
  se.integrator = IntegratorKind::kExact;  // force law is nonlinear by default
  auto e = make_rotor_backend(rig(), se);
  try {
    e->configure();
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("plant.integrator"), std::string::npos) << err.what();
  }
}

}  // namespace
}  // namespace amb::rotor
