// Experiment loading pieces used by the delay sweep and the step response: with_loop_delay() gives the loop
// delay asked for, split over the two directions, and keeps the controller settings; reference_V() steps at
// its time in sensor volts; the rotor experiments of the repository load, with their judged windows; every
// shipped experiment loads, and a number outside its range (from the rig file or from physics) is refused
// naming the full key, the value and the range.
#include "core/experiment/experiment.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/control/lqg_tuning.hpp"
#include "core/control/tpf_controller.hpp"
#include "core/design/controller_factory.hpp"
#include "core/util/error.hpp"

namespace amb::experiment {
namespace {

// An edited experiment, written outside configs/ (where ShippedConfigs lists the files, perhaps while this
// runs in another process) with its rig file made absolute. The caller removes it.
std::filesystem::path write_edited_experiment(std::string toml, const std::string& stem) {
  const std::string relative = "rig_file = \"../rigs/";
  const auto at = toml.find(relative);
  if (at != std::string::npos)
    toml.replace(at, relative.size(),
                 "rig_file = \"" + std::filesystem::absolute("configs/rigs").string() + "/");
  const std::filesystem::path f =
      std::filesystem::temp_directory_path() / (stem + "_" + std::to_string(::getpid()) + ".toml");
  std::ofstream(f) << toml;
  return f;
}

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
  ASSERT_EQ(e.windows.size(), 5u);
  EXPECT_EQ(e.windows[0].label, "lift_off");
  EXPECT_FALSE(e.windows[0].judged);
  EXPECT_TRUE(e.windows[1].judged);
  EXPECT_EQ(e.windows[2].label, "regulator_off");
  EXPECT_FALSE(e.windows[3].judged);  // the regulator's switch
  EXPECT_EQ(e.windows[4].label, "regulator_on");
  EXPECT_EQ(e.loop_steps, 8);
  EXPECT_EQ(e.rig, "rotor");
}

TEST(Regulator, TheDemoSwitchesTheForceRegulatorOnAtItsSpeed) {
  const Experiment e = load_experiment("configs/experiments/demo.toml");
  EXPECT_TRUE(e.controller.regulator.enabled);
  EXPECT_EQ(e.controller.regulator.target, "force");
  EXPECT_EQ(e.controller.regulator.design_speed_rpm, 4000.0);
  EXPECT_EQ(e.controller.regulator.on_at_s, 2.5);
  EXPECT_FALSE(
      load_experiment("configs/experiments/rotor_regulation_none.toml").controller.regulator.enabled);
  // Without the table's defaults named: ramp and exosystem noise are filled in.
  const Experiment f = load_experiment("configs/experiments/rotor_regulation_displacement.toml");
  EXPECT_EQ(f.controller.regulator.ramp_s, 0.1);
  EXPECT_EQ(f.controller.regulator.exosystem_noise, 1e-2);
  EXPECT_NE(resolved_toml(f).find("exosystem_noise"), std::string::npos);
}

// Only amb-sim has the plant's truth: amb-run and amb-shore refuse feedback = "state", naming the key, the
// value and themselves; output feedback passes.
TEST(Regulator, StateFeedbackIsRefusedWhereThereIsNoTruth) {
  const Experiment e = load_experiment("configs/experiments/rotor_dre_sweep_state.toml");
  EXPECT_EQ(e.controller.regulator.feedback, "state");
  try {
    refuse_state_feedback(e, "amb-shore");
    ADD_FAILURE() << "expected a ConfigError";
  } catch (const ConfigError& x) {
    const std::string what = x.what();
    EXPECT_NE(what.find("controller.regulator.feedback = \"state\""), std::string::npos) << what;
    EXPECT_NE(what.find("amb-shore"), std::string::npos) << what;
  }
  const Experiment o = load_experiment("configs/experiments/rotor_dre_sweep.toml");
  EXPECT_EQ(o.controller.regulator.feedback, "output");
  EXPECT_NO_THROW(refuse_state_feedback(o, "amb-shore"));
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
  const std::filesystem::path bad = write_edited_experiment(toml, "bad_predictor");
  try {
    (void)load_experiment(bad);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("controller.predictor"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find("exact"), std::string::npos) << err.what();
  }
  std::filesystem::remove(bad);
}

// configs/experiments/<file> with one edit (`from` replaced by `to`), loaded; its error message, or "" if it
// loads.
std::string load_edited(const std::string& file, const std::string& from, const std::string& to,
                        Experiment* out = nullptr) {
  std::ifstream in("configs/experiments/" + file);
  std::stringstream text;
  text << in.rdbuf();
  std::string toml = text.str();
  if (!from.empty()) {
    const auto at = toml.find(from);
    if (at == std::string::npos) return "edit not found: " + from;
    toml.replace(at, from.size(), to);
  }
  const std::filesystem::path f = write_edited_experiment(toml, "edited");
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

std::string load_edited_demo_realtime(const std::string& from, const std::string& to,
                                      Experiment* out = nullptr) {
  return load_edited("demo_realtime.toml", from, to, out);
}

TEST(Realtime, TheJitterBudgetJoinsTheLoopDelayAndThePlacementIsRead) {
  Experiment e;
  ASSERT_EQ(load_edited_demo_realtime("", "", &e), "");
  EXPECT_EQ(e.cable_loop_steps, 4);  // the demo's 117 km at 6 kHz
  EXPECT_EQ(e.jitter_budget_steps, 12);
  EXPECT_EQ(e.loop_steps, 16);  // what the controller is designed for and the rig's playout applies
  ASSERT_EQ(e.run.placement.count("rig"), 1u);
  EXPECT_EQ(e.run.placement.at("rig").cpus, std::vector<int>{1});
  EXPECT_EQ(e.run.placement.at("rig").policy, "fifo");
  EXPECT_EQ(e.run.placement.at("rig").priority, 50);
  EXPECT_EQ(e.run.placement.at("monitor").policy, "other");
  EXPECT_EQ(e.run.placement.at("rig").idle_latency_us, 0);      // idle CPUs poll while the rig runs
  EXPECT_EQ(e.run.placement.at("monitor").idle_latency_us, -1);  // absent: no request

  auto refused = [](const std::string& what, const std::string& key, const std::string& value) {
    EXPECT_NE(what.find(key), std::string::npos) << what;
    EXPECT_NE(what.find(value), std::string::npos) << what;
  };
  refused(load_edited_demo_realtime("mode = \"realtime\"", "mode = \"lockstep\""),
          "realtime.jitter_budget_steps", "12");
  refused(load_edited_demo_realtime("jitter_budget_steps = 12", "jitter_budget_steps = 253"), "loop delay",
          "256");
  refused(load_edited_demo_realtime("jitter_budget_steps = 12", "jitter_budget_steps = -1"),
          "realtime.jitter_budget_steps", "-1");
  refused(load_edited_demo_realtime("cpus = [1]", "cpus = [-1]"), "run.placement.rig.cpus", "-1");
  refused(load_edited_demo_realtime("policy = \"fifo\"", "policy = \"deadline\""), "run.placement.rig.policy",
          "deadline");
  refused(load_edited_demo_realtime("priority = 50", "priority = 99"), "run.placement.rig.priority", "99");
  refused(load_edited_demo_realtime("[run.placement.monitor]\npolicy = \"other\"",
                                    "[run.placement.monitor]\npolicy = \"other\"\npriority = 3"),
          "run.placement.monitor.priority", "3");
  const std::string rig_idle = "priority = 50\ndds_priority = 55\nidle_latency_us = 0";
  refused(load_edited_demo_realtime(rig_idle, "priority = 50\ndds_priority = 55\nidle_latency_us = -1"),
          "run.placement.rig.idle_latency_us", "-1");
  refused(load_edited_demo_realtime(rig_idle, "priority = 50\ndds_priority = 55\nidle_latency_us = 2000000"),
          "run.placement.rig.idle_latency_us", "2000000");
}

TEST(Realtime, TheForecastIsReadAndRefusedWhereNoControllerGivesIt) {
  // The rotor has 4 command channels: at most 128 / 4 = 32 forecast steps per command.
  const std::string keys = "forecast_steps = 32             # 32 x 4 channels: the most a command carries\n"
                           "forecast = \"periodic\"";
  auto with = [](const std::string& steps, const std::string& kind) {
    return "forecast_steps = " + steps + "\nforecast = \"" + kind + "\"";
  };
  Experiment e;
  ASSERT_EQ(load_edited_demo_realtime("", "", &e), "");
  EXPECT_EQ(e.forecast_steps, 32);
  EXPECT_EQ(e.forecast, "periodic");
  ASSERT_EQ(load_edited_demo_realtime(keys, with("8", "model"), &e), "");
  EXPECT_EQ(e.forecast_steps, 8);
  EXPECT_EQ(e.forecast, "model");
  ASSERT_EQ(load_edited("rotor_levitation_tpf_8ts.toml", "", "", &e), "");
  EXPECT_EQ(e.forecast_steps, 0) << "off unless asked for";
  auto refused = [](const std::string& what, const std::string& key_value, const std::string& why) {
    EXPECT_NE(what.find(key_value), std::string::npos) << what;
    EXPECT_NE(what.find(why), std::string::npos) << what;
  };
  refused(load_edited_demo_realtime(keys, with("33", "periodic")), "realtime.forecast_steps = 33", "[0, 32]");
  refused(load_edited_demo_realtime(keys, with("-1", "periodic")), "realtime.forecast_steps = -1", "[0, 32]");
  refused(load_edited_demo_realtime(keys, with("2.5", "periodic")), "realtime.forecast_steps = 2.5", "");
  refused(load_edited_demo_realtime(keys, with("16", "spline")), "realtime.forecast", "spline");
  // The model's forecast is the plain TPF's; the periodic one needs no controller of its own.
  const std::string regulator = "\n[controller.regulator]\ntarget = \"force\"\ndesign_speed_rpm = 4000.0";
  refused(load_edited_demo_realtime(keys, with("16", "model") + regulator), "realtime.forecast_steps = 16",
          "needs a controller that forecasts");
  ASSERT_EQ(load_edited_demo_realtime(keys, with("16", "periodic") + regulator, &e), "");
  EXPECT_TRUE(e.controller.regulator.enabled);
  // Lockstep resolves one command per step: no forecast there.
  refused(load_edited("rotor_levitation_tpf_8ts.toml", "[controller]", "[realtime]\nforecast_steps = 8\n[controller]"),
          "realtime.forecast_steps = 8", "mode = \"realtime\" only");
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

TEST(LqgWeights, TheBeamLqgTakesItsIntegratorAndKalmanNoiseFromTheConfig) {
  // Without the keys: the defaults every beam experiment used before the keys (BeamLqgTuning).
  const control::BeamLqgTuning defaults;
  const Experiment plain = load_experiment("configs/experiments/beam_levitation.toml");
  EXPECT_EQ(plain.controller.lqg_integral_weight, defaults.integral_weight);
  EXPECT_EQ(plain.controller.process_noise, defaults.process_noise);
  EXPECT_EQ(plain.controller.sensor_noise, defaults.sensor_noise);
  // The unregulated baseline of the differential regulator sets them; integral_weight = 0 drops the
  // integrator (one state fewer).
  Experiment e = load_experiment("configs/experiments/beam_ramp_1200_none.toml");
  EXPECT_EQ(e.controller.lqg_integral_weight, 2500.0);
  EXPECT_EQ(e.controller.process_noise, 1e-6);
  const int with_integrator = control::make_controller(e)->linear_model()->states();
  e.controller.lqg_integral_weight = 0.0;
  EXPECT_EQ(control::make_controller(e)->linear_model()->states(), with_integrator - 1);
  // With a regulator the beam runs the regulator's own observer: the keys are not taken there.
  const std::string what =
      load_edited("beam_dre_ramp_1200.toml", "kind = \"lqg\"\n", "kind = \"lqg\"\nprocess_noise = 1e-6\n");
  EXPECT_NE(what.find("controller.process_noise"), std::string::npos) << what;
}

TEST(ShippedConfigs, EveryExperimentFileOfTheRepositoryLoads) {
  int loaded = 0;
  for (const char* folder : {"configs/experiments", "configs/deploy", "tests/integration/configs"}) {
    for (const auto& entry : std::filesystem::directory_iterator(folder)) {
      if (entry.path().extension() != ".toml") continue;
      SCOPED_TRACE(entry.path().string());
      Experiment e;
      EXPECT_NO_THROW(e = load_experiment(entry.path()));
      EXPECT_GT(e.rig_info.max_speed_rad_s, 0.0);  // every rig file states its maximum speed
      ++loaded;
    }
  }
  EXPECT_GE(loaded, 30);  // 24 experiments, 3 deployments, 3 integration configs when this was written
}

// One number out of its range: the file, the edit, then what the message must name (the full key, the value
// as printed, and the range or its source).
struct OutOfRange {
  const char* file;
  const char* from;
  const char* to;
  std::vector<std::string> named;
};

TEST(Ranges, ANumberOutsideItsRangeIsRefusedNamingTheKeyTheValueAndTheRange) {
  // clang-format off
  const std::vector<OutOfRange> cases = {
      // The three of the issue: each ran into a lost rotor before.
      {"demo.toml", "unbalance_kg_m = 2.0e-5         # 20 g mm", "unbalance_kg_m = 1e308",
       {"plant.unbalance[0].unbalance_kg_m = 1e+308", "must be in [0, ", "load capacity", "max_speed_rpm"}},
      {"demo.toml", "phase_deg = 0.0", "phase_deg = -1e308",
       {"plant.unbalance[0].phase_deg = -1e+308", "must be in [-360, 360]"}},
      {"demo.toml", "from_rpm = 0.0", "from_rpm = 1e308",
       {"plant.speed.from_rpm = 1e+308", "must be in [0, 18000]", "max_speed_rpm"}},
      // The root table.
      {"demo.toml", "duration_s = 3.5", "duration_s = 1e308", {"duration_s = 1e+308", "must be in (0, 3600]"}},
      // [plant]: the rig's clearance (0.25 mm), its AMBs' load capacity, its stations.
      {"demo.toml", "force_law = \"nonlinear\"", "initial_nde_x_m = 1e-3",
       {"plant.initial_nde_x_m = 0.001", "must be in [-0.00025, 0.00025]", "touchdown.clearance_m"}},
      {"demo.toml", "force_law = \"nonlinear\"", "initial_de_x_m = 2e-4\ninitial_de_y_m = -2e-4",
       {"plant.initial_de_y_m = -2e-04", "radius", "touchdown.clearance_m"}},
      {"demo.toml", "force_law = \"nonlinear\"", "gravity_m_s2 = 100",
       {"plant.gravity_m_s2 = 100", "must be in [0, 32.01", "load capacity"}},
      {"demo.toml", "force_law = \"nonlinear\"", "abs_tol_displacement_m = 1.0",
       {"plant.abs_tol_displacement_m = 1", "touchdown.clearance_m"}},
      {"demo.toml", "unbalance_kg_m = 2.0e-5", "unbalance_kg_m = 3.0e-4", {}},  // in range, with the other plane
      // 3e-4 kg m is within the bound of 4.05e-4 kg m (812.5 N + 625 N over (18000 rpm)^2) for one plane, not
      // for two.
      {"demo.toml", "2.0e-5         # 20 g mm\nphase_deg = 0.0\n[[plant.unbalance]]\nz_m = 0.8                       # disk 2\nunbalance_kg_m = 2.0e-5",
       "3.0e-4\nphase_deg = 0.0\n[[plant.unbalance]]\nz_m = 0.8\nunbalance_kg_m = 3.0e-4",
       {"plant.unbalance[1].unbalance_kg_m = 3e-04", "the planes together (6e-04 kg m)"}},
      {"demo.toml", "z_m = 0.4 ", "z_m = 0.41", {"plant.unbalance[0].z_m = 0.41", "station"}},
      {"demo.toml", "to_rpm = 4000.0", "to_rpm = 18001", {"plant.speed.to_rpm = 18001", "max_speed_rpm"}},
      {"demo.toml", "to_rpm = 4000.0", "to_rpm = nan", {"plant.speed.to_rpm = nan", "must be finite"}},
      // [controller]
      {"demo.toml", "kind = \"tpf\" ", "integral_gain = 1e308\nkind = \"tpf\"",
       {"controller.integral_gain = 1e+308", "must be in [0, 1e+08]"}},
      {"demo.toml", "kind = \"tpf\" ", "sensor_noise = 1e3\nkind = \"tpf\"",
       {"controller.sensor_noise = 1000", "sensor range"}},
      {"demo.toml", "kind = \"tpf\" ", "reference_step = 0.01\nkind = \"tpf\"",
       {"controller.reference_step = 0.01", "clearance, in m"}},
      {"demo.toml", "kind = \"tpf\" ", "notch_hz = 7000\nkind = \"tpf\"", {"controller.notch_hz = 7000", "Nyquist"}},
      // [controller.regulator]: the rig's speed, the run's times.
      {"rotor_regulation_force.toml", "design_speed_rpm = 6000.0", "design_speed_rpm = 1e308",
       {"controller.regulator.design_speed_rpm = 1e+308", "must be in (0, 18000]", "max_speed_rpm"}},
      {"rotor_regulation_force.toml", "on_at_s = 1.0", "on_at_s = 1e308",
       {"controller.regulator.on_at_s = 1e+308", "must be in [0, 2]", "duration_s"}},
      {"rotor_regulation_force.toml", "ramp_s = 0.1", "ramp_s = 0.1\nexosystem_noise = 0",
       {"controller.regulator.exosystem_noise = 0", "must be in [1e-08, 1e+08]"}},
      {"rotor_regulation_force.toml", "kind = \"tpf\"\n", "kind = \"pid\"\n",
       {"controller.regulator", "needs kind = \"tpf\" (rotor)", "not \"pid\""}},
      {"rotor_regulation_force.toml", "target = \"force\"", "target = \"vibration\"",
       {"controller.regulator.target = \"vibration\""}},
      // The differential regulator's keys (issue 17).
      {"rotor_dre_sweep.toml", "method = \"dre\"", "method = \"spline\"",
       {"controller.regulator.method = \"spline\"", "dre"}},
      {"rotor_dre_sweep.toml", "max_speed_rpm = 8000.0", "max_speed_rpm = 500.0",
       {"controller.regulator.max_speed_rpm = 500", "must be >= min_speed_rpm = 800"}},
      {"rotor_dre_sweep.toml", "min_speed_rpm = 800.0", "min_speed_rpm = 0.0",
       {"controller.regulator.min_speed_rpm = 0", "must be in (0, 18000]"}},
      {"rotor_dre_sweep_stabilized.toml", "min_decay_rad_s = 5.0", "min_decay_rad_s = -1",
       {"controller.regulator.min_decay_rad_s = -1", "must be in (0, 1e+05]"}},
      {"rotor_dre_sweep.toml", "anti_stable = \"bounded\"", "anti_stable = \"ignored\"",
       {"controller.regulator.anti_stable = \"ignored\"", "stabilized"}},
      {"rotor_dre_sweep.toml", "method = \"dre\"", "method = \"constant\"",
       {"controller.regulator.anti_stable", "applies to method = \"dre\""}},
      // State feedback on the plant's truth: the rotor's time-varying regulators only.
      {"rotor_dre_sweep_state.toml", "\nfeedback = \"state\"", "\nfeedback = \"truth\"",
       {"controller.regulator.feedback = \"truth\"", "output"}},
      {"beam_dre_980rpm.toml", "method = \"dre\"", "method = \"dre\"\nfeedback = \"state\"",
       {"controller.regulator.feedback = \"state\"", "applies to the rotor"}},
      {"rotor_lut_sweep.toml", "table_step_rpm = 500.0", "table_step_rpm = 1e308",
       {"controller.regulator.table_step_rpm = 1e+308", "max_speed_rpm"}},
      {"beam_regulation_685rpm.toml", "design_speed_rpm = 685.0", "design_speed_rpm = 1300",
       {"controller.regulator.design_speed_rpm = 1300", "must be in (0, 1200]"}},
      {"beam_regulation_685rpm.toml", "target = \"displacement\"", "target = \"force\"",
       {"controller.regulator.target = \"force\"", "tilt angle"}},
      // The beam LQG's integrator and Kalman filter (issue 17's unregulated baselines).
      {"beam_ramp_1200_none.toml", "process_noise = 1e-6 ", "process_noise = 5.0 ",
       {"controller.process_noise = 5", "command range"}},
      {"beam_ramp_1200_none.toml", "integral_weight = 2500.0", "integral_weight = -1",
       {"controller.integral_weight = -1", "must be in [0, 1e+08]"}},
      // [link.*]: delays, loss, jitter, outages, and the loop delay they make.
      {"demo.toml", "cable_length_km = 67.0", "cable_length_km = 1e308",
       {"link.uplink.cable_length_km = 1e+308", "must be in [0, 40075]"}},
      {"demo.toml", "cable_length_km = 67.0", "cable_length_km = 20000.0", {"loop delay", "1000"}},
      {"demo.toml", "cable_length_km = 50.0", "cable_length_km = 50.0\nequipment_latency_s = 5",
       {"link.downlink.equipment_latency_s = 5", "must be in [0, 1]"}},
      {"demo.toml", "cable_length_km = 50.0", "cable_length_km = 50.0\noutages = [{start_s = 1.0, end_s = 1e308}]",
       {"link.downlink.outages[0].end_s = 1e+308", "must be in [0, 3600]"}},
      {"demo.toml", "[[windows]]", "[link.uplink.loss]\nmodel = \"bernoulli\"\nprobability = 1.5\n[[windows]]",
       {"link.uplink.loss.probability = 1.5", "must be in [0, 1]"}},
      {"demo.toml", "[[windows]]", "[link.uplink.jitter]\ndistribution = \"normal\"\nstd_s = 1e308\n[[windows]]",
       {"link.uplink.jitter.std_s = 1e+308", "must be in [0, 1]"}},
      // [[windows]], [monitor], [dds]
      {"demo.toml", "t0_s = 2.0", "t0_s = -1e308", {"windows[2].t0_s = -1e+308", "must be in [0, 3.5)"}},
      {"demo.toml", "[[windows]]", "[monitor]\nstatus_period_s = 1e308\n[[windows]]",
       {"monitor.status_period_s = 1e+308", "must be in (0, 3600]"}},
      {"demo.toml", "[[windows]]", "[dds]\nshore_domain = 1000\n[[windows]]",
       {"dds.shore_domain = 1000", "must be in [0, 232]"}},
      // [realtime] and [run.placement]
      {"demo_realtime.toml", "jitter_budget_steps = 12", "jitter_budget_steps = 1000000",
       {"realtime.jitter_budget_steps = 1000000", "must be in [0, 255]"}},
      {"demo_realtime.toml", "cpus = [1]", "cpus = [1e308]", {"run.placement.rig.cpus[0] = 1e+308", "[0, 1023]"}},
      // The beam: its rails (0.013 rad), its ADC range, its motor's 1,200 rpm.
      {"beam_demo.toml", "initial_angle_rad = -0.013", "initial_angle_rad = -0.02",
       {"plant.initial_angle_rad = -0.02", "must be in [-0.013, 0.013]", "rail_angle_rad"}},
      {"beam_demo.toml", "sensor_noise_std_V = 0.002", "sensor_noise_std_V = 1e308",
       {"plant.sensor_noise_std_V = 1e+308", "must be in [0, 10]", "sensor.range_V"}},
      {"beam_demo.toml", "speed_rpm = [0.0, 0.0, 600.0, 600.0]", "speed_rpm = [0.0, 0.0, 1300.0, 600.0]",
       {"plant.speed.speed_rpm[2] = 1300", "must be in [0, 1200]", "max_speed_rpm"}},
  };
  // clang-format on
  for (const OutOfRange& c : cases) {
    SCOPED_TRACE(std::string(c.file) + ": " + c.to);
    const std::string what = load_edited(c.file, c.from, c.to);
    if (c.named.empty()) {
      EXPECT_EQ(what, "");
      continue;
    }
    ASSERT_NE(what, "") << "accepted";
    for (const std::string& n : c.named)
      EXPECT_NE(what.find(n), std::string::npos) << what << "\n lacks: " << n;
  }
}

}  // namespace
}  // namespace amb::experiment
