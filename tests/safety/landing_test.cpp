// The rig's landing (core/safety/rig_supervisor.hpp, [landing]): each rig file's rest position is where
// its simulated plant comes to rest with the amplifiers off; a landing after the run brings the speed
// down, puts the rotor (or the beam) on its touchdown bearings (rail) with a contact force well below an
// abrupt drop's, switches the amplifiers off, and logs itself apart from the experiment (summary.json's
// `landing`, its contacts not among the touchdowns); a fallback that cannot hold lands the rotor; a
// landing at [landing] at_s ends the judged run there; and a landing step allocates nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/backend/plant_factory.hpp"
#include "core/monitor/run_summary.hpp"
#include "core/monitor/sample_log.hpp"
#include "core/safety/rig_supervisor.hpp"
#include "tests/support/alloc_counter.hpp"
#include "tools/sim_runner.hpp"

namespace amb::safety {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("amb_landing_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// A short lockstep experiment of rig `rig` ("beam" | "rotor") with `extra` TOML appended.
experiment::Experiment experiment_of(const std::string& rig, const std::string& name, double duration_s,
                                     const std::string& extra) {
  const fs::path f = temp_dir(name) / "experiment.toml";
  std::ofstream out(f);
  out << "name = \"" << name << "\"\nrig = \"" << rig << "\"\nrig_file = \""
      << fs::absolute("configs/rigs/" + rig + ".toml").string() << "\"\nmode = \"lockstep\"\nduration_s = "
      << duration_s << "\n";
  if (rig == "beam") {
    out << "[plant]\ninitial_angle_rad = 0.0\n[controller]\nkind = \"lqg\"\n";
  } else {
    out << "[controller]\nkind = \"tpf\"\n";
  }
  out << extra;
  out.close();
  return experiment::load_experiment(f);
}

struct Landed {
  std::vector<monitor::TruthRecord> truth, landing;
  monitor::RunSummary summary;
  sim::SimOutcome outcome;
};

Landed run(const experiment::Experiment& e) {
  const fs::path log = temp_dir(e.name + "_run") / "log.h5";
  Landed r;
  r.outcome = sim::run_lockstep_sim(e, log);
  const monitor::SampleLogReader reader(log.string());
  r.truth = reader.truth();
  r.landing = reader.landing();
  r.summary = monitor::summarize_run(reader, monitor::describe_run(reader, log.string()), monitor::RunExtras{});
  return r;
}

double peak_contact(const std::vector<monitor::TruthRecord>& rows) {
  double p = 0.0;
  for (const auto& r : rows) p = std::max(p, r.contact_force_N);
  return p;
}

// ---- the rest position ----------------------------------------------------------------------------

class RestPosition : public ::testing::TestWithParam<std::string> {};

TEST_P(RestPosition, IsWhereThePlantComesToRestWithItsAmplifiersOff) {
  const auto e = experiment_of(GetParam(), "rest_" + GetParam(), 1.0, "");
  auto plant = plant::make_plant(e);
  ChannelVector zero;
  zero.size = plant->info().command_channels.size();
  plant->amplifiers_off(0.0);
  const auto steps = static_cast<int>(1.0 / e.sample_time_s);  // the beam's coil currents decay slowly
  for (int k = 0; k < steps; ++k) ASSERT_EQ(plant->step(zero), plant::StepStatus::kOk) << plant->last_error();
  plant::Measurement m;
  plant->measure(m);
  const double clearance_V = e.rig_info.clearance_m * e.rig_info.sensor_gain_V_per_unit;
  for (std::size_t c = 0; c < m.sensor_V.size; ++c) {
    EXPECT_NEAR(m.sensor_V[c], e.landing.rest_V[c], 0.05 * clearance_V)
        << e.rig_info.sensor_channels[c] << ": the plant rests at " << m.sensor_V[c] << " V";
  }
}

INSTANTIATE_TEST_SUITE_P(Rigs, RestPosition, ::testing::Values("beam", "rotor"));

// ---- a landing after the run ----------------------------------------------------------------------

void expect_landed_after_the_run(const Landed& r, const experiment::Experiment& e) {
  ASSERT_FALSE(r.outcome.solver_failed) << r.outcome.solver_error;
  EXPECT_TRUE(r.outcome.landed);
  ASSERT_EQ(r.truth.size(), static_cast<std::size_t>(e.steps)) << "the experiment's rows are all in /truth";
  ASSERT_FALSE(r.landing.empty());
  EXPECT_EQ(r.landing.front().step, static_cast<std::uint64_t>(e.steps));
  EXPECT_EQ(r.landing.front().landing_reason, 1u);  // end of run
  EXPECT_EQ(r.landing.back().landing_phase, 5u);    // landed
  EXPECT_LT(std::abs(r.landing.back().speed_rad_s), 1.0) << "the drive brought the speed down";
  const double clearance_V = e.rig_info.clearance_m * e.rig_info.sensor_gain_V_per_unit;
  for (std::size_t c = 0; c < r.landing.back().channel_count; ++c)
    EXPECT_NEAR(r.landing.back().sensor_V[c], e.landing.rest_V[c], 0.05 * clearance_V)
        << "it rests on its touchdown bearings (rail), " << e.rig_info.sensor_channels[c];
  for (std::size_t c = 0; c < r.landing.back().channel_count; ++c)
    EXPECT_EQ(r.landing.back().applied_command_V[c], 0.0) << "0 V once landed";
  // Apart from the experiment: none of its contacts is a touchdown of the run.
  EXPECT_EQ(r.truth.back().touchdown_events, r.summary.touchdowns);
  const auto& j = r.summary.summary["landing"];
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["reason"], "end_of_run");
  EXPECT_TRUE(j["landed"].get<bool>());
  EXPECT_FALSE(j["early"].get<bool>());
  EXPECT_GE(j["contacts"].get<int>(), 1);
  EXPECT_TRUE(r.summary.ok) << r.summary.summary["not_ok_reasons"].dump();
}

TEST(Landing, BeamAfterTheRunIsGentlerThanADrop) {
  const std::string spin = "[plant.speed]\nkind = \"constant\"\nspeed_rpm = 685.0\n";
  const auto e = experiment_of("beam", "beam_land", 1.5, spin);
  const Landed soft = run(e);
  expect_landed_after_the_run(soft, e);
  EXPECT_GT(soft.landing.front().speed_rad_s, 60.0);
  // The same beam dropped at once from the centre: no descent, the amplifiers off in one sample.
  const auto drop_e = experiment_of("beam", "beam_drop", 1.5,
                                    spin + "[landing]\ndescent_s = 0.0005\nsettle_s = 0.0\namplifiers_off_s = 0.0\n");
  const Landed drop = run(drop_e);
  ASSERT_TRUE(drop.outcome.landed);
  EXPECT_LT(peak_contact(soft.landing), 0.5 * peak_contact(drop.landing))
      << "landing " << peak_contact(soft.landing) << " N m, drop " << peak_contact(drop.landing) << " N m";
}

TEST(Landing, RotorAfterTheRunSpinsDownAndIsGentlerThanADrop) {
  const std::string spin = "[plant.speed]\nkind = \"constant\"\nspeed_rpm = 3000.0\n";
  const auto e = experiment_of("rotor", "rotor_land", 0.3, spin);
  const Landed soft = run(e);
  expect_landed_after_the_run(soft, e);
  EXPECT_GT(soft.landing.front().speed_rad_s, 300.0);
  const auto drop_e = experiment_of("rotor", "rotor_drop", 0.3,
                                    spin + "[landing]\nspin_down_rpm_per_s = 3e6\ndescent_s = 0.0001\n"
                                           "settle_s = 0.0\namplifiers_off_s = 0.0\n");
  const Landed drop = run(drop_e);
  ASSERT_TRUE(drop.outcome.landed);
  EXPECT_LT(peak_contact(soft.landing), 0.5 * peak_contact(drop.landing))
      << "landing " << peak_contact(soft.landing) << " N, drop " << peak_contact(drop.landing) << " N";
}

TEST(Landing, OnCommandEndsTheJudgedRunThere) {
  const auto e = experiment_of("beam", "beam_at", 2.0, "[landing]\nat_s = 1.0\n");
  const Landed r = run(e);
  ASSERT_FALSE(r.outcome.solver_failed) << r.outcome.solver_error;
  EXPECT_EQ(r.truth.size(), static_cast<std::size_t>(std::llround(1.0 / e.sample_time_s)));
  ASSERT_FALSE(r.landing.empty());
  EXPECT_EQ(r.landing.front().landing_reason, 4u);  // on command
  EXPECT_EQ(r.landing.back().landing_phase, 5u);
  const auto& j = r.summary.summary["landing"];
  EXPECT_TRUE(j["early"].get<bool>());
  // The steps after it are the landing's rows: explained, so the log is whole.
  EXPECT_TRUE(r.summary.complete) << r.summary.streams.dump();
  EXPECT_EQ(r.summary.streams["truth"]["explained"].get<std::uint64_t>(), e.steps - r.truth.size());
}

TEST(Landing, OffLeavesTheRunAsItWas) {
  const auto e = experiment_of("beam", "beam_off", 0.5, "[landing]\nenabled = false\n");
  const Landed r = run(e);
  EXPECT_FALSE(r.outcome.landed);
  EXPECT_TRUE(r.landing.empty());
  EXPECT_TRUE(r.summary.summary["landing"].is_null());
}

// ---- the supervisor -------------------------------------------------------------------------------

TEST(LandingSupervisor, AFallbackThatCannotHoldLandsAfterItsGrace) {
  const auto e = experiment_of("beam", "cannot_hold", 10.0, "");
  RigSupervisor sup(e);
  plant::Measurement m;
  m.sensor_V.size = 1;
  link::RigCommand none;
  none.command_V.size = 1;
  const double clearance_V = e.rig_info.clearance_m * e.rig_info.sensor_gain_V_per_unit;
  // No command ever: the watchdog trips at once; the beam then hangs at 80 % of the rail angle.
  m.sensor_V[0] = 0.8 * clearance_V;
  const auto grace = static_cast<std::int64_t>(std::llround(0.2 / e.sample_time_s));
  std::int64_t k = 0;
  for (; k < grace; ++k) {
    sup.step(k, m, none, -1);
    ASSERT_NE(sup.mode(), RigMode::kLanding) << "within the fallback's grace, step " << k;
  }
  for (; k < grace + 20 && !sup.landing(); ++k) sup.step(k, m, none, -1);
  EXPECT_TRUE(sup.landing());
  EXPECT_EQ(sup.landing_reason(), LandingReason::kCannotHold);
  // Within the fraction it holds: no landing.
  RigSupervisor holding(e);
  m.sensor_V[0] = 0.3 * clearance_V;
  for (std::int64_t j = 0; j < 4 * grace; ++j) holding.step(j, m, none, -1);
  EXPECT_FALSE(holding.landing());
}

TEST(LandingSupervisor, ALandingStepAllocatesNothing) {
  const auto e = experiment_of("rotor", "alloc", 1.0, "");
  auto plant = plant::make_plant(e);
  RigSupervisor sup(e);
  plant::Measurement m;
  link::RigCommand none;
  none.command_V.size = 4;
  // One step first: CVODE allocates its linear solver's matrices on its first step.
  plant->measure(m);
  ASSERT_EQ(plant->step(sup.step(0, m, none, -1)), plant::StepStatus::kOk);
  sup.request_landing(LandingReason::kEndOfRun);
  const test::AllocationCounter counter;
  std::int64_t k = 1;
  for (; k < 40000 && !sup.landed(); ++k) {
    plant->measure(m);
    const ChannelVector& u = sup.step(k, m, none, -1);
    sup.act_on(*plant);
    ASSERT_EQ(plant->step(u), plant::StepStatus::kOk);
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(sup.landed()) << "after " << k << " steps";
}

}  // namespace
}  // namespace amb::safety
