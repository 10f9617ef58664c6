// Experiment loading pieces used by the delay sweep and the step response: with_loop_delay() gives the loop
// delay asked for, split over the two directions, and keeps the controller settings; reference_V() steps at
// its time in sensor volts; the rotor experiments of the repository load, with their judged windows.
#include "core/sim/experiment.hpp"

#include <gtest/gtest.h>

#include "core/util/error.hpp"

namespace amb::sim {
namespace {

TEST(WithLoopDelay, GivesTheLoopDelayAskedForSplitOverTheDirections) {
  const Experiment base = load_experiment("configs/experiments/rotor_levitation_tpf_8ts.toml");
  ASSERT_EQ(base.loop_steps, 8);
  for (int d : {1, 2, 3, 8, 15, 16}) {
    const Experiment e = with_loop_delay(base, d);
    EXPECT_EQ(e.loop_steps, d);
    EXPECT_EQ(e.uplink_steps, d / 2);  // ceil((d - 1) / 2)
    EXPECT_EQ(e.downlink_steps, (d - 1) / 2);
    EXPECT_EQ(e.min_loop_steps, d);  // constant delays: fully pipelined lockstep
    EXPECT_EQ(e.controller.kind, "tpf");
    EXPECT_EQ(e.controller.design_loop_delay_steps, 0);  // the TPF follows the loop delay
    EXPECT_EQ(e.name, "rotor_levitation_tpf_8ts_loop" + std::to_string(d));
  }
  EXPECT_THROW((void)with_loop_delay(base, 0), ConfigError);
}

TEST(ReferenceStep, StepsAtItsTimeInSensorVolts) {
  const Experiment e = load_experiment("configs/experiments/rotor_step_tpf.toml");
  plant::PlantInfo info;
  info.sensor_gain_V_per_unit = 8000.0;
  const auto step_at = static_cast<std::int64_t>(std::llround(0.4 / e.sample_time_s));
  EXPECT_EQ(reference_V(e, info, step_at - 1), 0.0);
  EXPECT_NEAR(reference_V(e, info, step_at), 2.54e-5 * 8000.0, 1e-12);
}

TEST(Windows, TransientsAreReportedButNotJudged) {
  const Experiment e = load_experiment("configs/experiments/demo.toml");
  ASSERT_EQ(e.windows.size(), 3u);
  EXPECT_EQ(e.windows[0].label, "lift_off");
  EXPECT_FALSE(e.windows[0].judged);
  EXPECT_TRUE(e.windows[1].judged);
  EXPECT_EQ(e.loop_steps, 8);
  EXPECT_EQ(e.rig, "rotor");
}

}  // namespace
}  // namespace amb::sim
