// Experiment loading pieces used by the delay sweep and the step response: with_loop_delay() gives the loop
// delay asked for, split over the two directions, and keeps the controller settings; reference_V() steps at
// its time in sensor volts; the rotor experiments of the repository load, with their judged windows.
#include "core/experiment/experiment.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/control/tpf_controller.hpp"
#include "core/design/controller_factory.hpp"
#include "core/util/error.hpp"

namespace amb::experiment {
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
  ASSERT_EQ(e.rig_info.sensor_gain_V_per_unit, 8000.0);  // from the rig file
  const auto step_at = static_cast<std::int64_t>(std::llround(0.4 / e.sample_time_s));
  EXPECT_EQ(reference_V(e, step_at - 1), 0.0);
  EXPECT_NEAR(reference_V(e, step_at), 2.54e-5 * 8000.0, 1e-12);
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

TEST(Predictor, TheFullPredictorExperimentLoadsAndABadPredictorNamesTheKey) {
  const Experiment e = load_experiment("configs/experiments/rotor_levitation_tpf_full_20ts.toml");
  EXPECT_EQ(e.loop_steps, 20);
  EXPECT_EQ(e.controller.predictor, "full");
  EXPECT_EQ(e.controller.integral_gain, 0.0);
  EXPECT_EQ(e.controller.disturbance_noise, 1e-5);
  EXPECT_EQ(load_experiment("configs/experiments/rotor_levitation_tpf_8ts.toml").controller.predictor,
            "truncated");

  // The same file with predictor = "exact": refused, naming the key and the value.
  std::ifstream in("configs/experiments/rotor_levitation_tpf_full_20ts.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string toml = text.str();
  const auto line = toml.find("\npredictor = \"full\"");  // the key, not the comment above it
  ASSERT_NE(line, std::string::npos);
  const auto at = line + 1;
  toml.replace(at, 18, "predictor = \"exact\"");
  const std::filesystem::path bad = std::filesystem::absolute("configs/experiments") /
                                    ("bad_predictor_" + std::to_string(::getpid()) + ".toml");
  std::ofstream(bad) << toml;
  try {
    (void)load_experiment(bad);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("controller.predictor"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find("exact"), std::string::npos) << err.what();
  }
  std::filesystem::remove(bad);
}

// demo_realtime.toml with one edit (`from` replaced by `to`), loaded; its error message, or "" if it loads.
std::string load_edited_demo_realtime(const std::string& from, const std::string& to,
                                      Experiment* out = nullptr) {
  std::ifstream in("configs/experiments/demo_realtime.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string toml = text.str();
  if (!from.empty()) {
    const auto at = toml.find(from);
    if (at == std::string::npos) return "edit not found: " + from;
    toml.replace(at, from.size(), to);
  }
  const std::filesystem::path f = std::filesystem::absolute("configs/experiments") /
                                  ("edited_realtime_" + std::to_string(::getpid()) + ".toml");
  std::ofstream(f) << toml;
  std::string what;
  try {
    const Experiment e = load_experiment(f);
    if (out != nullptr) *out = e;
  } catch (const ConfigError& err) {
    what = err.what();
  }
  std::filesystem::remove(f);
  return what;
}

TEST(Realtime, TheJitterBudgetJoinsTheLoopDelayAndThePlacementIsRead) {
  Experiment e;
  ASSERT_EQ(load_edited_demo_realtime("", "", &e), "");
  EXPECT_EQ(e.cable_loop_steps, 4);  // the demo's 117 km at 6 kHz
  EXPECT_EQ(e.jitter_budget_steps, 10);
  EXPECT_EQ(e.loop_steps, 14);  // what the controller is designed for and the rig's playout applies
  ASSERT_EQ(e.run.placement.count("rig"), 1u);
  EXPECT_EQ(e.run.placement.at("rig").cpus, std::vector<int>{1});
  EXPECT_EQ(e.run.placement.at("rig").policy, "fifo");
  EXPECT_EQ(e.run.placement.at("rig").priority, 50);
  EXPECT_EQ(e.run.placement.at("monitor").policy, "other");

  auto refused = [](const std::string& what, const std::string& key, const std::string& value) {
    EXPECT_NE(what.find(key), std::string::npos) << what;
    EXPECT_NE(what.find(value), std::string::npos) << what;
  };
  refused(load_edited_demo_realtime("mode = \"realtime\"", "mode = \"lockstep\""),
          "realtime.jitter_budget_steps", "10");
  refused(load_edited_demo_realtime("jitter_budget_steps = 10", "jitter_budget_steps = 253"), "loop delay",
          "256");
  refused(load_edited_demo_realtime("jitter_budget_steps = 10", "jitter_budget_steps = -1"),
          "realtime.jitter_budget_steps", "-1");
  refused(load_edited_demo_realtime("cpus = [1]", "cpus = [-1]"), "run.placement.rig.cpus", "-1");
  refused(load_edited_demo_realtime("policy = \"fifo\"", "policy = \"deadline\""), "run.placement.rig.policy",
          "deadline");
  refused(load_edited_demo_realtime("priority = 50", "priority = 99"), "run.placement.rig.priority", "99");
  refused(load_edited_demo_realtime("[run.placement.monitor]\npolicy = \"other\"",
                                    "[run.placement.monitor]\npolicy = \"other\"\npriority = 3"),
          "run.placement.monitor.priority", "3");
}

TEST(LqgWeights, TheRotorLqgTakesItsWeightsFromTheConfig) {
  // integral_weight > 0 adds one integrator per channel to the delay-unaware LQG (4 more states).
  Experiment e = load_experiment("configs/experiments/rotor_levitation_lqg_3ts.toml");
  EXPECT_EQ(e.controller.lqg_integral_weight, 0.0);
  EXPECT_EQ(e.controller.process_noise, 3.0);  // the LQG's own default, not the TPF's 5e-2
  const int plain = control::make_controller(e)->linear_model()->states();
  e.controller.lqg_integral_weight = 1e4;
  EXPECT_EQ(control::make_controller(e)->linear_model()->states(), plain + 4);
}

}  // namespace
}  // namespace amb::experiment
