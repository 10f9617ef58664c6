// One const plant model, several states: two states of one shared model stepped interleaved each equal,
// bit for bit, a lone backend stepped alone with the same commands (beam and rotor); the model copied or
// analysed while a state is being stepped; the rotor's air-gap diagnosis kept per state.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/backend/rotor_pd_loop.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>

#include "core/backend/beam_backend.hpp"
#include "core/backend/rotor_backend.hpp"

namespace amb::plant {
namespace {

using ::testing::HasSubstr;

// Bit-for-bit equality of what a backend publishes and what the monitor sees.
void expect_same(const Measurement& a, const Measurement& b, int k) {
  ASSERT_EQ(a.step, b.step) << "step " << k;
  EXPECT_EQ(a.time_s, b.time_s) << "step " << k;
  ASSERT_EQ(a.sensor_V.size, b.sensor_V.size);
  for (std::size_t c = 0; c < a.sensor_V.size; ++c) EXPECT_EQ(a.sensor_V[c], b.sensor_V[c]) << "step " << k;
  EXPECT_EQ(a.speed_rad_s, b.speed_rad_s);
  EXPECT_EQ(a.rotor_angle_rad, b.rotor_angle_rad);
  EXPECT_EQ(a.saturated, b.saturated) << "step " << k;
  EXPECT_EQ(a.contact, b.contact) << "step " << k;
}

void expect_same(const Truth& a, const Truth& b, int k) {
  EXPECT_EQ(a.time_s, b.time_s) << "step " << k;
  ASSERT_EQ(a.displacement_bearing_m.size, b.displacement_bearing_m.size);
  for (std::size_t c = 0; c < a.displacement_bearing_m.size; ++c) {
    EXPECT_EQ(a.displacement_sensor_m[c], b.displacement_sensor_m[c]) << "step " << k;
    EXPECT_EQ(a.displacement_bearing_m[c], b.displacement_bearing_m[c]) << "step " << k;
    EXPECT_EQ(a.force_N[c], b.force_N[c]) << "step " << k;
  }
  ASSERT_EQ(a.current_A.size, b.current_A.size);
  for (std::size_t c = 0; c < a.current_A.size; ++c)
    EXPECT_EQ(a.current_A[c], b.current_A[c]) << "step " << k;
  EXPECT_EQ(a.contact, b.contact) << "step " << k;
  EXPECT_EQ(a.touchdown_events, b.touchdown_events) << "step " << k;
}

BeamParameters beam_params() {
  return parse_beam_parameters(config::parse_file("configs/rigs/beam.toml"), "beam.toml");
}

BeamScenario beam_scenario() {
  BeamScenario sc;
  sc.speed = SpeedProfile::constant(980 * kRpmToRadS);  // unbalance torque
  sc.sensor_noise_std_V = 0.01;                         // the random generator is part of the state
  sc.initial_angle_rad = -0.5 * beam_params().rail_angle_rad;
  return sc;
}

// Rail to rail (contacts, root events, touchdowns), with a NaN now and then.
double beam_command_a(int k) {
  if (k % 997 == 0) return std::numeric_limits<double>::quiet_NaN();
  const int phase = (k / 120) % 4;
  return phase == 0 ? 2.0 : phase == 1 ? 0.0 : phase == 2 ? -2.0 : 0.5;
}

double beam_command_b(int k) { return 1.5 * std::sin(2.0 * std::numbers::pi * 3.0 * k / 2000.0); }

TEST(ModelStateTest, TwoBeamStatesOfOneModelSteppedInterleavedEachMatchALoneBackend) {
  const auto model = std::make_shared<const BeamPlantModel>(beam_params(), beam_scenario());
  BeamBackend a(model), b(model);  // one model, two states
  BeamBackend lone_a(beam_params(), beam_scenario()), lone_b(beam_params(), beam_scenario());
  a.configure();
  b.configure();
  lone_a.configure();
  lone_b.configure();
  ASSERT_EQ(&a.model(), &b.model());
  ChannelVector ua, ub;
  ua.size = ub.size = 1;
  Measurement ma, mb, mla, mlb;
  Truth ta, tb, tla, tlb;
  double max_difference = 0.0;
  const int steps = 3000;
  for (int k = 0; k < steps; ++k) {
    ua[0] = beam_command_a(k);
    ub[0] = beam_command_b(k);
    a.measure(ma);
    b.measure(mb);
    ASSERT_EQ(a.step(ua), StepStatus::kOk) << a.last_error();
    ASSERT_EQ(b.step(ub), StepStatus::kOk) << b.last_error();
    a.truth(ta);
    b.truth(tb);
    lone_a.measure(mla);
    ASSERT_EQ(lone_a.step(ua), StepStatus::kOk);
    lone_a.truth(tla);
    expect_same(ma, mla, k);
    expect_same(ta, tla, k);
    max_difference =
        std::max(max_difference, std::abs(ta.displacement_sensor_m[0] - tb.displacement_sensor_m[0]));
  }
  for (int k = 0; k < steps; ++k) {  // b's lone twin after a's, so that the two never ran together
    ub[0] = beam_command_b(k);
    lone_b.measure(mlb);
    ASSERT_EQ(lone_b.step(ub), StepStatus::kOk);
  }
  lone_b.truth(tlb);
  b.measure(mb);
  lone_b.measure(mlb);
  expect_same(mb, mlb, steps);
  expect_same(tb, tlb, steps);
  // The two states really went different ways, and a's did hit the rails.
  EXPECT_GT(max_difference, 1e-3);
  EXPECT_GT(ta.touchdown_events, 5u);
  EXPECT_NE(ta.touchdown_events, tb.touchdown_events);
  EXPECT_EQ(a.current_step(), steps);
}

TEST(ModelStateTest, BeamModelCopiedAndLinearisedWhileAStateIsStepped) {
  const auto model = std::make_shared<const BeamPlantModel>(beam_params(), beam_scenario());
  BeamBackend running(model), lone(beam_params(), beam_scenario());
  running.configure();
  lone.configure();
  const BeamLinearModel before = model->ode().linearized();
  ChannelVector u;
  u.size = 1;
  Truth t, tl;
  for (int k = 0; k < 600; ++k) {
    u[0] = beam_command_a(k);
    ASSERT_EQ(running.step(u), StepStatus::kOk);
    ASSERT_EQ(lone.step(u), StepStatus::kOk);
    if (k == 300) {
      // Analysis in the middle of a run: a copy of the model, linearised, and a state of the copy.
      const BeamPlantModel copy = *model;
      const BeamLinearModel lin = copy.ode().linearized();
      EXPECT_EQ(lin.A, before.A);
      EXPECT_EQ(lin.B, before.B);
      BeamPlantState s = copy.make_state();
      copy.reset(s);
      EXPECT_EQ(s.current_step(), 0);
      for (int j = 0; j <= k; ++j) {
        ChannelVector v;
        v.size = 1;
        v[0] = beam_command_a(j);
        ASSERT_EQ(copy.step(s, v), StepStatus::kOk);
      }
      Truth tc;
      copy.truth(s, tc);
      running.truth(t);
      expect_same(tc, t, k);
    }
  }
  running.truth(t);
  lone.truth(tl);
  expect_same(t, tl, 600);
  EXPECT_EQ(model->ode().linearized().A, before.A);
}

const rotor::RotorRigConfig& rotor_rig() {
  static const rotor::RotorRigConfig r = rotor::load_rotor_rig("configs/rigs/rotor.toml");
  return r;
}

using test::PdLoop;

rotor::RotorScenario rotor_scenario() {
  rotor::RotorScenario sc;  // nonlinear force law, touchdown, gravity
  sc.speed = SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
  sc.unbalance.push_back({0.4, 1e-4, 0.0});
  return sc;
}

// One rotor run of `steps` samples closed by `loop` with excitation amplitude `exc_V`, one sample per call.
struct RotorRun {
  explicit RotorRun(double excitation_V) : exc_V(excitation_V) {}
  PdLoop loop;
  double exc_V;
  Measurement m;
  Truth t;
  StepStatus step_once(PlantBackend& p, int k) {
    p.measure(m);
    const StepStatus s = p.step(loop.update(m, exc_V * std::sin(2 * std::numbers::pi * 170.0 * k / 12000.0)));
    p.truth(t);
    return s;
  }
};

TEST(ModelStateTest, TwoRotorStatesOfOneModelSteppedInterleavedEachMatchALoneBackend) {
  const auto model = std::make_shared<const rotor::RotorPlantModel>(rotor_rig(), rotor_scenario());
  auto a = rotor::make_rotor_backend(model), b = rotor::make_rotor_backend(model);
  auto lone_a = rotor::make_rotor_backend(rotor_rig(), rotor_scenario());
  auto lone_b = rotor::make_rotor_backend(rotor_rig(), rotor_scenario());
  a->configure();
  b->configure();
  lone_a->configure();
  lone_b->configure();
  RotorRun ra(0.0), rb(0.5), rla(0.0), rlb(0.5);
  const int steps = 600;  // 50 ms
  double max_difference = 0.0;
  for (int k = 0; k < steps; ++k) {
    ASSERT_EQ(ra.step_once(*a, k), StepStatus::kOk) << a->last_error();
    ASSERT_EQ(rb.step_once(*b, k), StepStatus::kOk) << b->last_error();
    if (k == steps / 2) {
      // Analysis while the states run: the linear model at the scenario's speed from the shared model.
      const numerics::StateSpace lin =
          model->ode().linear_model_with_gravity(model->scenario().speed.speed_rad_s(0));
      EXPECT_EQ(lin.states(), model->ode().state_size() + 16);
    }
    ASSERT_EQ(rla.step_once(*lone_a, k), StepStatus::kOk);
    expect_same(ra.m, rla.m, k);
    expect_same(ra.t, rla.t, k);
    for (int c = 0; c < 4; ++c) {
      max_difference =
          std::max(max_difference, std::abs(ra.t.displacement_bearing_m[c] - rb.t.displacement_bearing_m[c]));
    }
  }
  for (int k = 0; k < steps; ++k) ASSERT_EQ(rlb.step_once(*lone_b, k), StepStatus::kOk);
  expect_same(rb.m, rlb.m, steps);
  expect_same(rb.t, rlb.t, steps);
  EXPECT_GT(max_difference, 1e-7) << "the two states should differ";
  EXPECT_STREQ(a->last_error(), "");
}

// The rotor without control and without touchdown bearings falls into the air gap: the nonlinear force
// law refuses the state, CVODE gives up, and last_error() names the bearing; the other state of the same
// model, levitated, reports nothing.
TEST(ModelStateTest, AirGapViolationIsReportedByTheStateThatHadIt) {
  rotor::RotorScenario sc;
  sc.touchdown = false;
  const auto model = std::make_shared<const rotor::RotorPlantModel>(rotor_rig(), sc);
  auto falling = rotor::make_rotor_backend(model), held = rotor::make_rotor_backend(model);
  falling->configure();
  held->configure();
  ChannelVector zero;
  zero.size = 4;
  RotorRun rh(0.0);
  bool failed = false;
  for (int k = 0; k < 12000 && !failed; ++k) {
    failed = falling->step(zero) != StepStatus::kOk;
    ASSERT_EQ(rh.step_once(*held, k), StepStatus::kOk) << held->last_error();
  }
  ASSERT_TRUE(failed);
  const std::string message = falling->last_error();
  std::printf("%s\n", message.c_str());
  EXPECT_THAT(message, HasSubstr("bearing displacement reached"));
  EXPECT_THAT(message, HasSubstr(", the air gap is "));
  EXPECT_THAT(message,
              HasSubstr("(the rotor hit the stator: the touchdown bearings did not hold it; the controller "
                        "lost it)"));
  EXPECT_STREQ(held->last_error(), "");
  // reset() forgets the violation.
  falling->reset();
  EXPECT_THAT(falling->last_error(), ::testing::Not(HasSubstr("bearing displacement")));
}

}  // namespace
}  // namespace amb::plant
