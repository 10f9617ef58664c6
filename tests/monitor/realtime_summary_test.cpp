// The realtime section of summary.json, the report's "Real time" section and its plots, from synthetic
// realtime logs whose ages, on-time steps and loop timing are known by construction.
#include "core/monitor/realtime_summary.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/monitor/run_folder.hpp"
#include "core/monitor/sample_log.hpp"
#include "tests/monitor/test_files.hpp"

namespace amb::monitor {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::temp_dir;

constexpr std::uint64_t kSteps = 12000;  // 1 s at 12 kHz
constexpr std::uint64_t kLoop = 10;      // design loop delay L: cable 8 (4 up + 3 down + 1) + budget 2
constexpr std::uint64_t kCable = 8;

struct RealtimeRun {
  std::string mode = "realtime";
  bool late_every_50th = false;        // steps k >= L with k % 50 == 0 miss their command (2 % of them)
  std::uint64_t behind_schedule = 12;  // of kSteps rig iterations (12: exactly 0.1 %, still sustained)
};

TruthRecord truth_at(std::uint64_t k, const RealtimeRun& run) {
  TruthRecord t;
  t.step = k;
  t.time_s = static_cast<double>(k) / 12000.0;
  t.channel_count = 4;
  t.coil_count = 4;
  t.force_count = 4;
  t.speed_rad_s = 100.0;
  t.rotor_angle_rad = std::fmod(0.01 * static_cast<double>(k), 6.28);
  t.wake_late_ns = 1000 + static_cast<std::int64_t>(k % 7) * 100;
  const bool late = run.late_every_50th && k >= kLoop && k % 50 == 0;
  // The newest command received is the cable's 8 samples old, 9 at every 100th step, 11 at k % 1000 == 1
  // (0.1 %: below p99.9); in the late run 11 at every 50th step, whose command then came too late.
  if (k >= kCable) {
    std::uint64_t age = kCable;
    if (run.late_every_50th) {
      if (k % 50 == 0) age = 11;
    } else if (k % 100 == 0) {
      age = 9;
    } else if (k % 1000 == 1) {
      age = 11;
    }
    t.newest_from_step = k - age;
  }
  // The playout buffer applies at step k the command from k - L; a late step holds the previous one.
  if (k >= kLoop) {
    t.applied_from_step = late ? k - kLoop - 1 : k - kLoop;
    t.applied_apply_step = late ? k - 1 : k;
  } else {
    t.applied_from_step = UINT64_MAX;
    t.applied_apply_step = UINT64_MAX;
  }
  if (run.mode == "lockstep") {
    t.newest_from_step = UINT64_MAX;
    t.wake_late_ns = 0;
  }
  return t;
}

LoopTimingRecord timing(std::uint64_t iterations, std::uint64_t behind, double scale) {
  return {iterations,   behind,       1e-6 * scale, 5e-6 * scale, 9e-6 * scale,
          2e-5 * scale, 3e-6 * scale, 6e-6 * scale, 8e-6 * scale, 1.5e-5 * scale};
}

void write_realtime_log(const std::string& path, const RealtimeRun& run) {
  LogMetadata m;
  m.name = "synthetic_realtime";
  m.rig = "rotor";
  m.mode = run.mode;
  m.sample_rate_hz = 12000.0;
  m.duration_s = 1.0;
  m.loop_steps = kLoop;
  m.cable_loop_steps = kCable;
  m.jitter_budget_steps = kLoop - kCable;
  m.configured_delay_s = static_cast<double>(kLoop) / 12000.0;
  m.expected_steps = kSteps;
  m.channel_names = {"NDEX", "NDEY", "DEX", "DEY"};
  m.clearance_m = 250e-6;
  m.sensor_gain_V_per_unit = 8000.0;
  SampleLogWriter w(path, m);
  for (std::uint64_t k = 0; k < kSteps; ++k) w.append(truth_at(k, run));
  const std::uint64_t on_time = run.late_every_50th ? 11751 : 11990;
  RigStatusRecord rs{1, kSteps - 1, 4, 239, 239, 0, 0, 2e-5};
  rs.on_time_steps = on_time;
  rs.rejected_commands = 3;
  rs.timing = timing(kSteps, run.behind_schedule, 1.0);
  RigStatusRecord early = rs;  // an earlier status: the last one holds the run's figures
  early.timing = timing(100, 50, 10.0);
  w.append(early);
  w.append(rs);
  ControllerStatusRecord cs{1, kSteps - 1, 3, kLoop, kSteps, 0, 0, 3e-5, 1e-5};
  cs.measured_loop_delay_steps = kLoop;
  cs.delay_departures = 5;
  cs.timing = timing(kSteps - kLoop, 0, 2.0);
  w.append(cs);
  LinkStatsRecord ls{1, 1, kSteps, kSteps, 0, 0, 3e-4, 3e-4, 3e-4, 3e-4};
  ls.timing = timing(2 * kSteps, 1, 3.0);
  w.append(ls);
  w.close();
}

json run_folder(const std::string& name, const RealtimeRun& run, const RunExtras& extras = {}) {
  const fs::path dir = temp_dir(name);
  write_realtime_log((dir / "log.h5").string(), run);
  return write_run_folder((dir / "log.h5").string(), (dir / "run").string(), extras);
}

/// The run folder run_folder(name, ...) wrote (temp_dir's naming).
fs::path run_dir(const std::string& name) {
  return fs::temp_directory_path() / ("amb_monitor_" + name + "_" + std::to_string(::getpid())) / "run";
}

/// Removes the run's scratch folder, unless AMB_MONITOR_KEEP=1 (to look at the report and plots).
void remove_run(const std::string& name) {
  if (std::getenv("AMB_MONITOR_KEEP") == nullptr) fs::remove_all(run_dir(name).parent_path());
}

std::string report_of(const std::string& name) {
  std::ifstream in(run_dir(name) / "report.md");
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(RealtimeSummary, AllStepsOnTimeIsSustainedWithTheBudgetItNeeds) {
  const json s = run_folder("rt_on_time", {});
  ASSERT_TRUE(s["realtime"].is_object()) << s.dump(2);
  const json& r = s["realtime"];
  EXPECT_EQ(r["steps"], kSteps);
  // Every step from L on applied the command from k - L: age L, all on time.
  EXPECT_EQ(r["applied_age_steps"]["steps"], kSteps - kLoop);
  EXPECT_EQ(r["applied_age_steps"]["histogram"], json({{"10", kSteps - kLoop}}));
  for (const char* q : {"p50", "p99", "p999", "max"}) EXPECT_EQ(r["applied_age_steps"][q], 10) << q;
  EXPECT_EQ(r["on_time"]["counted_from_step"], kLoop);
  EXPECT_EQ(r["on_time"]["steps"], kSteps - kLoop);
  EXPECT_EQ(r["on_time"]["on_time_steps"], kSteps - kLoop);
  EXPECT_EQ(r["on_time"]["missing_steps"], 0);
  EXPECT_EQ(r["on_time"]["fraction"].get<double>(), 1.0);
  // Arrival ages over the 11992 steps from 8 on: 11862 of 8, 119 of 9 (k % 100 == 0), 11 of 11.
  // p99 rank ceil(0.99 * 11992) = 11873 > 11862 -> 9; p99.9 rank 11981 = 11862 + 119 -> 9.
  const json& a = r["arrival_age_steps"];
  EXPECT_EQ(a["steps"], 11992);
  EXPECT_EQ(a["histogram"], json({{"8", 11862}, {"9", 119}, {"11", 11}}));
  EXPECT_EQ(a["p50"], 8);
  EXPECT_EQ(a["p99"], 9);
  EXPECT_EQ(a["p999"], 9);
  EXPECT_EQ(a["max"], 11);
  EXPECT_EQ(r["loop_steps"], kLoop);
  EXPECT_EQ(r["cable_loop_steps"], kCable);
  EXPECT_EQ(r["jitter_budget_steps"], 2);
  EXPECT_EQ(r["needed_jitter_budget_steps"], 2);  // 9 - 8 + 1
  // The processes' figures come from their last status records.
  const json& rig = r["processes"]["rig"];
  EXPECT_EQ(rig["iterations"], kSteps);
  EXPECT_EQ(rig["behind_schedule"], 12);
  EXPECT_DOUBLE_EQ(rig["behind_schedule_fraction"].get<double>(), 0.001);
  EXPECT_DOUBLE_EQ(rig["wake_p99_s"].get<double>(), 5e-6);
  EXPECT_DOUBLE_EQ(rig["cost_max_s"].get<double>(), 1.5e-5);
  EXPECT_DOUBLE_EQ(r["processes"]["shore"]["wake_p999_s"].get<double>(), 18e-6);
  EXPECT_EQ(r["processes"]["link"]["iterations"], 2 * kSteps);
  EXPECT_DOUBLE_EQ(r["processes"]["link"]["cost_p50_s"].get<double>(), 9e-6);
  EXPECT_EQ(r["rig"]["late_commands"], 239);
  EXPECT_EQ(r["rig"]["rejected_commands"], 3);
  EXPECT_EQ(r["shore"]["measured_loop_delay_steps"], kLoop);
  EXPECT_EQ(r["shore"]["delay_departures"], 5);
  EXPECT_TRUE(r["lost_log_batches"].is_null());  // a replay does not know them
  // 12 of 12000 behind schedule is exactly the 0.1 % allowed.
  EXPECT_EQ(r["sustained"], true);
  EXPECT_TRUE(r["reasons"].empty()) << r["reasons"];
  EXPECT_EQ(s["ok"], true);
  EXPECT_TRUE(s["not_ok_reasons"].empty());

  const std::string report = report_of("rt_on_time");
  EXPECT_NE(report.find("## Real time"), std::string::npos);
  EXPECT_NE(report.find("| rig | 12000 | 12 (0.1 %) | 1 / 5 / 20 | 3 / 6 / 15 |"), std::string::npos)
      << report;
  EXPECT_NE(report.find("**100 %**"), std::string::npos);
  EXPECT_NE(report.find("the host sustained the sample rate"), std::string::npos);
  EXPECT_NE(report.find("set `jitter_budget_steps = 2`"), std::string::npos);
  EXPECT_TRUE(fs::exists(run_dir("rt_on_time") / "plots" / "command_age.gp"));
  EXPECT_TRUE(fs::exists(run_dir("rt_on_time") / "plots" / "wake_late.gp"));
  std::ifstream ages(run_dir("rt_on_time") / "plots" / "command_age.dat");
  std::string header, row;
  std::getline(ages, header);
  std::getline(ages, row);
  EXPECT_EQ(row, "8 0 11862");  // age, applied, newest arrived
  remove_run("rt_on_time");
}

TEST(RealtimeSummary, TwoPercentLateStepsAreNotSustainedAndTheRunIsNotOk) {
  const json s = run_folder("rt_late", {.late_every_50th = true, .behind_schedule = 6});
  const json& r = s["realtime"];
  // 239 of the 11990 steps from L on (k = 50, 100, ..., 11950) held the command of the step before.
  EXPECT_EQ(r["on_time"]["steps"], 11990);
  EXPECT_EQ(r["on_time"]["on_time_steps"], 11751);
  EXPECT_EQ(r["on_time"]["missing_steps"], 239);
  EXPECT_DOUBLE_EQ(r["on_time"]["fraction"].get<double>(), 11751.0 / 11990.0);
  EXPECT_EQ(r["applied_age_steps"]["histogram"], json({{"10", 11751}, {"11", 239}}));
  EXPECT_EQ(r["applied_age_steps"]["p50"], 10);
  EXPECT_EQ(r["applied_age_steps"]["p99"], 11);  // rank 11871 > 11751
  // Arrival: 11753 of 8, 239 of 11: p99.9 is 11, so the host needs 11 - 8 + 1 = 4 (the run had 2).
  EXPECT_EQ(r["arrival_age_steps"]["histogram"], json({{"8", 11753}, {"11", 239}}));
  EXPECT_EQ(r["arrival_age_steps"]["p999"], 11);
  EXPECT_EQ(r["needed_jitter_budget_steps"], 4);
  EXPECT_EQ(r["sustained"], false);
  ASSERT_EQ(r["reasons"].size(), 1u) << r["reasons"];
  EXPECT_NE(r["reasons"][0].get<std::string>().find("steps on time 98 % < 99 % (11751 of 11990)"),
            std::string::npos)
      << r["reasons"][0];
  EXPECT_EQ(s["ok"], false);  // the streams are complete: the timing alone fails it
  ASSERT_EQ(s["not_ok_reasons"].size(), 1u);
  EXPECT_EQ(s["not_ok_reasons"][0].get<std::string>().rfind("realtime not sustained: steps on time", 0), 0u)
      << s["not_ok_reasons"][0];
  const std::string report = report_of("rt_late");
  EXPECT_NE(report.find("the host did not sustain the sample rate"), std::string::npos);
  EXPECT_NE(report.find("set `jitter_budget_steps = 4` (the run had 2)"), std::string::npos) << report;
  EXPECT_NE(report.find("| not ok because | realtime not sustained"), std::string::npos);
  remove_run("rt_late");
}

TEST(RealtimeSummary, StepsBehindScheduleAndLostBatchesFailTheVerdict) {
  RunExtras extras;
  extras.make_plots = false;
  extras.summary_extra["log_batches"] = {{"rig", {{"received", 499}, {"lost", 1}}},
                                         {"shore", {{"received", 500}, {"lost", 0}}}};
  const json s = run_folder("rt_behind", {.behind_schedule = 13}, extras);
  const json& r = s["realtime"];
  EXPECT_EQ(r["lost_log_batches"], 1);
  EXPECT_EQ(r["sustained"], false);
  ASSERT_EQ(r["reasons"].size(), 2u) << r["reasons"];
  EXPECT_EQ(
      r["reasons"][0].get<std::string>().rfind("rig steps behind schedule 0.108 % > 0.1 % (13 of 12000)", 0),
      0u)
      << r["reasons"][0];
  EXPECT_EQ(r["reasons"][1], "1 log batches lost");
  EXPECT_EQ(s["ok"], false);
  remove_run("rt_behind");
}

TEST(RealtimeSummary, LockstepHasNoRealtimeSection) {
  RunExtras extras;
  extras.make_plots = false;
  const json s = run_folder("rt_lockstep", {.mode = "lockstep"}, extras);
  EXPECT_TRUE(s.contains("realtime"));
  EXPECT_TRUE(s["realtime"].is_null());
  EXPECT_EQ(s["ok"], true);
  EXPECT_EQ(report_of("rt_lockstep").find("## Real time"), std::string::npos);
  remove_run("rt_lockstep");
}

TEST(RealtimeSummary, ALogWrittenBeforeTimingTruthClaimsNothingAndStillReads) {
  // The realtime log with the new members taken out again, as a log of an older build has it.
  const fs::path dir = temp_dir("rt_old");
  write_realtime_log((dir / "log.h5").string(), {});
  std::string out;
  const int rc = test::run_python(dir, R"(
import h5py, numpy as np, sys
f = h5py.File(sys.argv[1] + '/log.h5', 'r+')
def drop(name, members):
    a = f[name][:]
    keep = [n for n in a.dtype.names if n not in members and not n.startswith('timing_')]
    b = np.empty(a.shape, dtype=[(n, a.dtype[n]) for n in keep])
    for n in keep: b[n] = a[n]
    del f[name]
    f.create_dataset(name, data=b, maxshape=(None,), chunks=(4096,))
drop('truth', ['applied_apply_step', 'newest_from_step', 'wake_late_ns'])
drop('rig_status', ['on_time_steps', 'rejected_commands'])
drop('controller_status', ['measured_loop_delay_steps', 'delay_departures'])
drop('link_stats', [])
for a in ['cable_loop_steps', 'jitter_budget_steps']: del f.attrs[a]
print('dropped')
)",
                                  dir.string(), &out);
  if (rc == -1) GTEST_SKIP() << "/usr/bin/python3 with h5py and numpy is not available (python3-h5py)";
  ASSERT_EQ(rc, 0) << out;
  SampleLogReader reader((dir / "log.h5").string());
  EXPECT_FALSE(reader.has_member(Stream::kTruth, "applied_apply_step"));
  EXPECT_EQ(reader.truth().at(100).applied_apply_step, UINT64_MAX);  // the record's default
  EXPECT_EQ(reader.truth().at(100).applied_from_step, 90u);          // what the old log has
  EXPECT_EQ(reader.rig_status().back().timing.iterations, 0u);
  EXPECT_EQ(reader.metadata().cable_loop_steps, static_cast<std::int64_t>(kLoop));  // falls back to L

  RunExtras extras;
  extras.make_plots = false;
  const json s = write_run_folder((dir / "log.h5").string(), (dir / "run").string(), extras);
  const json& r = s["realtime"];
  EXPECT_TRUE(r["sustained"].is_null());
  ASSERT_EQ(r["reasons"].size(), 1u);
  EXPECT_EQ(r["reasons"][0], "the log holds no timing data (written before timing truth)");
  EXPECT_TRUE(r["processes"]["rig"].is_null());
  EXPECT_TRUE(r["arrival_age_steps"].is_null());
  EXPECT_TRUE(r["needed_jitter_budget_steps"].is_null());
  EXPECT_EQ(s["ok"], true);  // nothing claimed either way: the streams decide, as before
  if (std::getenv("AMB_MONITOR_KEEP") == nullptr) fs::remove_all(dir);
}

TEST(IntegerHistogram, NearestRankPercentiles) {
  IntegerHistogram h;
  EXPECT_EQ(h.percentile(0.5), 0);
  for (int i = 1; i <= 1000; ++i) h.add(i <= 990 ? 4 : 20 + i % 3);
  EXPECT_EQ(h.percentile(0.5), 4);
  EXPECT_EQ(h.percentile(0.99), 4);  // rank 990
  EXPECT_EQ(h.percentile(0.999), 22);
  EXPECT_EQ(h.max(), 22);
  EXPECT_EQ(h.count(), 1000u);
}

}  // namespace
}  // namespace amb::monitor
