// The decentralized PID baseline (core/control/pid_controller.hpp).
//
// Checks: the response to a unit step of the sensor voltage matches a hand computation of the
// backward-Euler recursion; the exported StateSpace reproduces update() sample by sample; conditional
// integration stops the integral while the output is clipped; a NaN or out-of-range sample is rejected
// and the last good value held; bad gains throw ConfigError naming the field; update() does not allocate.
#include "core/control/pid_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "core/util/error.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::control {
namespace {

constexpr double kTs = 1e-3;

std::unique_ptr<PidController> make(PidGains g, int channels = 1, double limit = 10.0) {
  PidControllerOptions o;
  o.channels = channels;
  o.sample_time_s = kTs;
  o.command_limit_V = limit;
  auto c = std::make_unique<PidController>(g, o);
  c->configure();
  c->activate();
  return c;
}

ControllerOutput step(PidController& c, double y) {
  ControllerInput in;
  in.sensor_V.size = static_cast<std::size_t>(c.input_size());
  for (std::size_t i = 0; i < in.sensor_V.size; ++i) in.sensor_V[i] = y;
  ControllerOutput out;
  c.update(in, out);
  return out;
}

TEST(PidController, StepResponseMatchesHandComputation) {
  PidGains g;
  g.kp = 2.0;
  g.ki = 100.0;
  g.kd = 0.01;
  g.derivative_filter_s = 4e-3;  // a = tau/(tau+Ts) = 0.8, c = 1/(tau+Ts) = 200
  auto owned = make(g);
  PidController& c = *owned;
  // By hand, y = 1 from k = 0 (y[-1] = 0):
  //   k=0: I = 0.1, D = 200,        u = -(2 + 0.1 + 0.01*200) = -4.1
  //   k=1: I = 0.2, D = 0.8*200,    u = -(2 + 0.2 + 1.6)      = -3.8
  //   k=2: I = 0.3, D = 0.64*200,   u = -(2 + 0.3 + 1.28)     = -3.58
  const double expected[] = {-4.1, -3.8, -3.58};
  for (double e : expected) EXPECT_NEAR(step(c, 1.0).command_V[0], e, 1e-12);
}

TEST(PidController, StateSpaceExportReproducesUpdate) {
  for (double lp_hz : {0.0, 50.0}) {
    for (double notch_hz : {0.0, 120.0}) {
      PidGains g;
      g.kp = 1.3;
      g.ki = 40.0;
      g.kd = 2e-3;
      g.derivative_filter_s = 2e-3;
      g.lowpass_hz = lp_hz;
      g.notch_hz = notch_hz;
      auto owned = make(g, 2, 1e9);
      PidController& c = *owned;
      const numerics::StateSpace s = c.to_state_space();
      ASSERT_EQ(s.inputs(), 2);
      ASSERT_EQ(s.states(), 2 * (3 + (lp_hz > 0 ? 2 : 0) + (notch_hz > 0 ? 2 : 0)));
      Eigen::VectorXd x = Eigen::VectorXd::Zero(s.states());
      for (int k = 0; k < 50; ++k) {
        const Eigen::Vector2d y(std::sin(0.3 * k), std::cos(0.17 * k));
        ControllerInput in;
        in.sensor_V.size = 2;
        in.sensor_V[0] = y[0];
        in.sensor_V[1] = y[1];
        ControllerOutput out;
        c.update(in, out);
        const Eigen::VectorXd u = s.C * x + s.D * y;
        x = s.A * x + s.B * y;
        EXPECT_NEAR(out.command_V[0], u[0], 1e-9) << "k = " << k << " lowpass " << lp_hz;
        EXPECT_NEAR(out.command_V[1], u[1], 1e-9) << "k = " << k << " lowpass " << lp_hz;
      }
    }
  }
}

TEST(PidController, ConditionalIntegrationStopsWindup) {
  PidGains g;
  g.kp = 1.0;
  g.ki = 100.0;
  g.kd = 0.0;
  auto owned = make(g, 1, 2.0);
  PidController& clipped = *owned;
  // y = 5 saturates the output at -2 V from the first sample; without anti-windup the integral would
  // reach 100 * 1e-3 * 5 * 200 = 100 V. With it, the integral stays 0, so when y returns to 0.5 the
  // output is -(0.5 + 0.05) at once instead of sitting on the limit.
  for (int k = 0; k < 200; ++k) {
    const auto out = step(clipped, 5.0);
    EXPECT_TRUE(out.saturated);
    EXPECT_DOUBLE_EQ(out.command_V[0], -2.0);
  }
  const auto out = step(clipped, 0.5);
  EXPECT_FALSE(out.saturated);
  EXPECT_NEAR(out.command_V[0], -0.55, 1e-12);
}

TEST(PidController, RejectsNanAndOutOfRangeHoldingLastGood) {
  PidGains g;
  g.kp = 1.0;
  g.ki = 0.0;
  g.kd = 0.0;
  auto owned = make(g);
  PidController& c = *owned;
  EXPECT_FALSE(step(c, 0.3).input_rejected);
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 11.0}) {
    const auto out = step(c, bad);
    EXPECT_TRUE(out.input_rejected) << bad;
    EXPECT_NEAR(out.command_V[0], -0.3, 1e-15) << bad;
    EXPECT_TRUE(std::isfinite(out.command_V[0]));
  }
}

TEST(PidController, BadGainsThrowNamingTheField) {
  PidGains g;
  g.derivative_filter_s = 0.0;
  PidController c(g, PidControllerOptions{});
  try {
    c.configure();
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("derivative_filter_s = 0"), std::string::npos) << e.what();
  }
  PidGains k;
  k.kp = -1.0;
  PidController d(k, PidControllerOptions{});
  EXPECT_THROW(d.configure(), ConfigError);
}

TEST(PidController, InactiveGivesZeroAndUpdateDoesNotAllocate) {
  PidGains g = default_rotor_pid_gains();
  g.lowpass_hz = 1000.0;
  g.notch_hz = 550.0;
  PidControllerOptions o;
  o.channels = 4;
  PidController c(g, o);
  c.configure();
  ControllerInput in;
  in.sensor_V.size = 4;
  for (std::size_t i = 0; i < 4; ++i) in.sensor_V[i] = 0.1 * static_cast<double>(i);
  ControllerOutput out;
  c.update(in, out);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(out.command_V[i], 0.0);
  c.activate();
  amb::test::AllocationCounter counter;
  for (int k = 0; k < 1000; ++k) {
    in.sensor_V[0] = k % 7 == 0 ? std::numeric_limits<double>::quiet_NaN() : 0.01 * k;
    c.update(in, out);
  }
  c.deactivate();
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace amb::control
