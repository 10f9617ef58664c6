// The run folder writer on a synthetic rotor log: summary.json schema, values against an independent
// least-squares fit (numpy, from the HDF5 file), completeness, delays, plots and report.
#include "core/monitor/run_folder.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "core/monitor/sample_log.hpp"
#include "core/util/error.hpp"
#include "tests/monitor/test_files.hpp"

namespace amb::monitor {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::run_python;
using test::temp_dir;
constexpr double kPi = 3.14159265358979323846;
constexpr double kFs = 12000.0;

struct SyntheticRun {
  std::uint64_t steps = 18000;  // 1.5 s
  double rpm = 6000.0;
  std::uint64_t skip_sensor_step = 0;  // > 0: drop this step from sensor_shore (a gap)
  bool nan_at_end = false;
  bool truth = true;      // false: hardware-like log without the truth stream
  double rpm_end = -1.0;  // >= 0: run-up from rpm to rpm_end over the run
};

/// A rotor run at constant speed: 1X of 20 um (regulator_off, t < 1 s) and 8 um (regulator_on) at every
/// channel, forward circular whirl at each bearing, 2X and noise; control voltage 1X 0.3 V; force 1X 40 N.
/// The link delays sensors by 4 samples and commands by 3 (loop 3 + 4 + 1 = 8 samples).
void write_synthetic_log(const std::string& path, const SyntheticRun& run) {
  LogMetadata m;
  m.name = "synthetic_regulation";
  m.rig = "rotor";
  m.mode = "lockstep";
  m.sample_rate_hz = kFs;
  m.duration_s = static_cast<double>(run.steps) / kFs;
  m.loop_steps = 8;
  m.configured_delay_s = 8.0 / kFs;
  m.expected_steps = run.steps;
  m.channel_names = {"NDEX", "NDEY", "DEX", "DEY"};
  m.clearance_m = 250e-6;
  m.displacement_unit = "m";
  m.sensor_gain_V_per_unit = 8000.0;
  m.windows = {{"regulator_off", 0.1, 1.0}, {"regulator_on", 1.0, 1.5}};
  m.config_toml = "name = \"synthetic_regulation\"\n";
  SampleLogWriter w(path, m);
  std::mt19937 gen(7);
  std::normal_distribution<double> noise(0.0, 1e-6);
  const double omega0 = run.rpm * 2.0 * kPi / 60.0;
  const double duration = static_cast<double>(run.steps) / kFs;
  const double alpha = run.rpm_end >= 0.0 ? (run.rpm_end - run.rpm) * 2.0 * kPi / 60.0 / duration : 0.0;
  const std::int64_t ts_ns = 83333;
  for (std::uint64_t k = 0; k < run.steps; ++k) {
    const double t = static_cast<double>(k) / kFs;
    const double th = std::fmod(omega0 * t + 0.5 * alpha * t * t, 2.0 * kPi);
    const double omega = omega0 + alpha * t;
    const double a = t < 1.0 ? 20e-6 : 8e-6;
    TruthRecord tr;
    tr.step = k;
    tr.time_s = t;
    tr.channel_count = 4;
    tr.coil_count = 4;
    tr.force_count = 4;
    for (int b = 0; b < 2; ++b) {
      const double ph = b == 0 ? 0.4 : -0.3;
      tr.displacement_sensor_m[2 * b] = a * std::cos(th - ph) + 0.2 * a * std::cos(2 * th) + noise(gen);
      tr.displacement_sensor_m[2 * b + 1] = a * std::sin(th - ph) + noise(gen);
    }
    for (int c = 0; c < 4; ++c) {
      tr.sensor_V[c] = 8000.0 * tr.displacement_sensor_m[c];
      tr.applied_command_V[c] = 0.3 * std::cos(th - 1.0 - c) + 0.01 * noise(gen) * 1e6;
      tr.force_N[c] = 40.0 * std::cos(th + 0.2 * c);
      tr.current_A[c] = 2.0 + 0.1 * std::cos(th);
    }
    if (run.nan_at_end && k == run.steps - 1) tr.displacement_sensor_m[0] = std::nan("");
    tr.speed_rad_s = omega;
    tr.rotor_angle_rad = th;
    tr.touchdown_events = 2;
    if (run.truth) w.append(tr);
    SensorRecord s;
    s.step = k;
    s.channel_count = 4;
    s.sensor_V = tr.sensor_V;
    s.speed_rad_s = omega;
    s.rotor_angle_rad = th;
    w.append(Stream::kSensorSubsea, s);
    s.link_delay_ns = 4 * ts_ns;
    if (k != run.skip_sensor_step || run.skip_sensor_step == 0) w.append(Stream::kSensorShore, s);
    CommandRecord c;
    c.from_step = k;
    c.apply_step = k + 8;
    c.channel_count = 4;
    c.command_V = tr.applied_command_V;
    w.append(Stream::kCommandShore, c);
    // As a lockstep rig receives them: one command per rig step k (apply_step = k), computed from
    // sample k - 8, and none yet for the first 8 steps (from_step UINT64_MAX).
    c.link_delay_ns = 3 * ts_ns;
    c.apply_step = k;
    c.from_step = k >= 8 ? k - 8 : UINT64_MAX;
    w.append(Stream::kCommandSubsea, c);
    w.append(LinkSampleRecord{0, 0, k, 4 * ts_ns, 0, 0});
    w.append(LinkSampleRecord{0, 1, k, 3 * ts_ns, 0, 0});
  }
  w.append(make_event(1.0, 12000, "regulator_on", 1.0, "displacement regulator"));
  w.close();
}

class RunFolderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(temp_dir("main"));
    write_synthetic_log((*dir_ / "log.h5").string(), {});
    summary_ = new json(write_run_folder((*dir_ / "log.h5").string(), (*dir_ / "run").string()));
  }
  static void TearDownTestSuite() {
    // AMB_MONITOR_KEEP=1 keeps the synthetic log and run folder for a look.
    if (std::getenv("AMB_MONITOR_KEEP") == nullptr) fs::remove_all(*dir_);
    delete dir_;
    delete summary_;
  }
  static fs::path* dir_;
  static json* summary_;
};
fs::path* RunFolderTest::dir_ = nullptr;
json* RunFolderTest::summary_ = nullptr;

TEST_F(RunFolderTest, SummaryHasEveryRequiredKeyWithTheRightType) {
  std::ifstream in(*dir_ / "run" / "summary.json");
  ASSERT_TRUE(in.good());
  const json s = json::parse(in);
  EXPECT_EQ(s, *summary_);
  for (const char* k : {"name", "rig", "mode", "iso14839_2_zone"}) EXPECT_TRUE(s.at(k).is_string()) << k;
  for (const char* k : {"ok", "stable", "api617_ok", "plots_ok"}) EXPECT_TRUE(s.at(k).is_boolean()) << k;
  for (const char* k : {"sample_rate_hz", "duration_s"}) EXPECT_TRUE(s.at(k).is_number_float()) << k;
  EXPECT_TRUE(s.at("touchdown_events").is_number_integer());
  for (const char* k : {"expected", "logged", "gaps"})
    EXPECT_TRUE(s.at("samples").at(k).is_number_integer()) << k;
  EXPECT_TRUE(s.at("delay").at("configured_s").is_number_float());
  EXPECT_TRUE(s.at("delay").at("loop_steps").is_number_integer());
  for (const char* k : {"measured_p50_s", "measured_p99_s", "measured_max_s"}) {
    EXPECT_TRUE(s.at("delay").at(k).is_number_float()) << k;
  }
  ASSERT_TRUE(s.at("windows").is_array());
  ASSERT_EQ(s["windows"].size(), 2u);
  for (const json& w : s["windows"]) {
    EXPECT_TRUE(w.at("label").is_string());
    EXPECT_TRUE(w.at("t0_s").is_number_float());
    EXPECT_TRUE(w.at("t1_s").is_number_float());
    for (const char* ch : {"NDEX", "NDEY", "DEX", "DEY"}) {
      for (const char* k : {"vib_0pk_m", "vib_pkpk_m", "vib_1x_m", "ctl_pkpk_V", "ctl_1x_V", "force_1x_N"}) {
        EXPECT_TRUE(w.at("channels").at(ch).at(k).is_number_float()) << ch << " " << k;
      }
    }
  }
  const std::string zone = s["iso14839_2_zone"];
  EXPECT_TRUE(zone == "A" || zone == "B" || zone == "C" || zone == "D");
  EXPECT_EQ(s["rig"], "rotor");
  EXPECT_EQ(s["mode"], "lockstep");
}

TEST_F(RunFolderTest, CompletenessDelaysAndVerdicts) {
  const json& s = *summary_;
  EXPECT_TRUE(s["ok"].get<bool>());
  EXPECT_EQ(s["samples"]["gaps"], 0);
  EXPECT_EQ(s["samples"]["expected"], 5 * 18000);  // sensor x2, command x2, truth
  EXPECT_EQ(s["samples"]["logged"], 5 * 18000);
  EXPECT_TRUE(s["stable"].get<bool>());
  EXPECT_EQ(s["touchdown_events"], 2);
  // Loop = 4 + 3 samples on the link + 1 computation sample; ns rounding of Ts is within 10 ns.
  EXPECT_NEAR(s["delay"]["measured_p50_s"].get<double>(), 8.0 / kFs, 2e-8);
  EXPECT_NEAR(s["delay"]["measured_p99_s"].get<double>(), 8.0 / kFs, 2e-8);
  EXPECT_NEAR(s["delay"]["measured_max_s"].get<double>(), 8.0 / kFs, 2e-8);
  EXPECT_EQ(s["delay"]["measured_steps"], 18000);
  // 20 um 1X + 4 um 2X + noise: radius ~24 um of Cmin 250 um -> zone A; pk-pk ~ 48 um > API 25.4 um.
  EXPECT_EQ(s["iso14839_2_zone"], "A");
  EXPECT_EQ(s["judged_windows_without_samples"], 0);
  EXPECT_FALSE(s["api617_ok"].get<bool>());
  EXPECT_EQ(s["windows"][1]["api617_ok"], true);  // 8 um 1X: pk-pk ~ 20 um
  // The experiment event and the API crossing are reported.
  bool regulator_on = false, api = false;
  for (const json& e : s["events"]) {
    regulator_on = regulator_on || e["kind"] == "regulator_on";
    api = api || e["kind"] == "api617_exceeded";
  }
  EXPECT_TRUE(regulator_on);
  EXPECT_TRUE(api);
  EXPECT_EQ(s["streams"]["sensor_shore"]["gaps"], 0);
}

TEST_F(RunFolderTest, WindowMetricsMatchTheSyntheticSignal) {
  const json& off = (*summary_)["windows"][0]["channels"];
  const json& on = (*summary_)["windows"][1]["channels"];
  for (const char* ch : {"NDEX", "NDEY", "DEX", "DEY"}) {
    EXPECT_NEAR(off[ch]["vib_1x_m"].get<double>(), 20e-6, 0.005 * 20e-6) << ch;
    EXPECT_NEAR(on[ch]["vib_1x_m"].get<double>(), 8e-6, 0.005 * 8e-6) << ch;
    EXPECT_NEAR(off[ch]["ctl_1x_V"].get<double>(), 0.3, 0.003) << ch;
    EXPECT_NEAR(off[ch]["force_1x_N"].get<double>(), 40.0, 0.01) << ch;
  }
  const json& orbit = (*summary_)["windows"][0]["orbits"]["NDE"];
  EXPECT_NEAR(orbit["sync_major_m"].get<double>(), 20e-6, 0.2e-6);
  EXPECT_NEAR(orbit["sync_minor_m"].get<double>(), 20e-6, 0.2e-6);
}

TEST_F(RunFolderTest, OneXEqualsAnIndependentLeastSquaresFitOnTheLoggedSamples) {
  std::string out;
  const int rc = run_python(*dir_, R"(
import h5py, json, numpy as np, sys, os
d = sys.argv[1]
f = h5py.File(os.path.join(d, 'log.h5'), 'r')
t = f['truth'][:]
s = json.load(open(os.path.join(d, 'run', 'summary.json')))
names = [n.decode() for n in f.attrs['channel_names']]
worst = 0.0
for w in s['windows']:
    sel = (t['time_s'] >= w['t0_s']) & (t['time_s'] < w['t1_s'])
    th = t['rotor_angle_rad'][sel]
    A = np.column_stack([np.ones(th.size), np.cos(th), np.sin(th)])
    for k, n in enumerate(names):
        for field, key in [('displacement_sensor_m', 'vib_1x_m'), ('applied_command_V', 'ctl_1x_V'),
                           ('force_N', 'force_1x_N')]:
            p = np.linalg.lstsq(A, t[field][sel, k], rcond=None)[0]
            amp = np.hypot(p[1], p[2])
            got = w['channels'][n][key]
            err = abs(got - amp) / amp
            worst = max(worst, err)
            assert err < 0.02, (w['label'], n, key, got, amp)
        x = t['displacement_sensor_m'][sel, k]
        assert abs(w['channels'][n]['vib_pkpk_m'] - (x.max() - x.min())) < 1e-15
        assert abs(w['channels'][n]['vib_0pk_m'] - np.abs(x).max()) < 1e-15
print('worst relative difference', worst)
)",
                            dir_->string(), &out);
  if (rc == -1) GTEST_SKIP() << "/usr/bin/python3 with h5py and numpy is not available (python3-h5py)";
  EXPECT_EQ(rc, 0) << out;
  std::cout << out;
}

TEST_F(RunFolderTest, PlotsReportAndResolvedConfigAreWritten) {
  const fs::path run = *dir_ / "run";
  EXPECT_TRUE(fs::exists(run / "report.md"));
  EXPECT_TRUE(fs::exists(run / "config.resolved.toml"));
  EXPECT_TRUE(fs::exists(run / "plots" / "trace.dat"));
  EXPECT_TRUE(fs::exists(run / "plots" / "traces.gp"));
  EXPECT_TRUE(fs::exists(run / "plots" / "delay_hist.gp"));
  EXPECT_TRUE(fs::exists(run / "plots" / "orbit_0_regulator_off.gp"));
  std::ifstream in(run / "report.md");
  const std::string report((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(report.find("| regulator_off |"), std::string::npos);
  EXPECT_NE(report.find("| regulator_on |"), std::string::npos);
  EXPECT_NE(report.find("ISO 14839-2"), std::string::npos);
  if (std::system("gnuplot --version > /dev/null 2>&1") != 0) {
    EXPECT_FALSE((*summary_)["plots_ok"].get<bool>());
    GTEST_SKIP() << "gnuplot is not installed (gnuplot-nox): scripts written, plots_ok = false";
  }
  EXPECT_TRUE((*summary_)["plots_ok"].get<bool>()) << (*summary_).value("plots_note", "");
  for (const json& p : (*summary_)["plots"]) {
    EXPECT_TRUE(fs::exists(run / p.get<std::string>())) << p;
    EXPECT_NE(report.find(p.get<std::string>()), std::string::npos) << p;
  }
}

TEST(RunFolder, GapsNanAndMissingGnuplotAreReported) {
  const fs::path dir = temp_dir("gaps");
  SyntheticRun run;
  run.steps = 3000;
  run.skip_sensor_step = 1234;
  run.nan_at_end = true;
  write_synthetic_log((dir / "log.h5").string(), run);
  RunExtras extras;
  extras.gnuplot = "/nonexistent/gnuplot";
  extras.summary_extra = {{"processes", {{"rig", 0}}}};
  const json s = write_run_folder((dir / "log.h5").string(), (dir / "run").string(), extras);
  EXPECT_FALSE(s["ok"].get<bool>());
  EXPECT_EQ(s["samples"]["gaps"], 1);
  EXPECT_EQ(s["streams"]["sensor_shore"]["missing"], 1);
  EXPECT_FALSE(s["stable"].get<bool>());  // NaN
  EXPECT_FALSE(s["plots_ok"].get<bool>());
  EXPECT_TRUE(fs::exists(dir / "run" / "plots" / "traces.gp"));
  EXPECT_EQ(s["processes"]["rig"], 0);
  fs::remove_all(dir);
}

TEST(RunFolder, AJudgedWindowTheRunNeverReachedFailsTheVerdicts) {
  // 0.5 s of log against windows up to 1.5 s (a run whose rotor was lost early): the empty judged window
  // cannot pass as zone A.
  const fs::path dir = temp_dir("short");
  SyntheticRun run;
  run.steps = 6000;
  write_synthetic_log((dir / "log.h5").string(), run);
  RunExtras extras;
  extras.make_plots = false;
  const json s = write_run_folder((dir / "log.h5").string(), (dir / "run").string(), extras);
  EXPECT_EQ(s["judged_windows_without_samples"], 1);
  EXPECT_EQ(s["iso14839_2_zone"], "D");
  EXPECT_FALSE(s["api617_ok"].get<bool>());
  EXPECT_FALSE(s["vib_0pk_limit_ok"].get<bool>());
  EXPECT_FALSE(s["stable"].get<bool>());
  fs::remove_all(dir);
}

TEST(RunFolder, WithoutTruthTheSensorVoltagesAndGainAreUsed) {
  const fs::path dir = temp_dir("notruth");
  SyntheticRun run;
  run.steps = 6000;
  run.truth = false;
  write_synthetic_log((dir / "log.h5").string(), run);
  RunExtras extras;
  extras.make_plots = false;
  const json s = write_run_folder((dir / "log.h5").string(), (dir / "run").string(), extras);
  EXPECT_EQ(s["sample_source"], "sensor_subsea");
  EXPECT_TRUE(s["ok"].get<bool>());
  EXPECT_EQ(s["samples"]["expected"], 4 * 6000);
  const json& ch = s["windows"][0]["channels"]["DEX"];
  EXPECT_NEAR(ch["vib_1x_m"].get<double>(), 20e-6, 0.005 * 20e-6);
  // Control voltage held from command_shore: the same 1X as the applied voltage.
  EXPECT_NEAR(ch["ctl_1x_V"].get<double>(), 0.3, 0.003);
  EXPECT_EQ(ch["force_1x_N"].get<double>(), 0.0);
  EXPECT_EQ(s["touchdown_events"], 0);
  fs::remove_all(dir);
}

TEST(RunFolder, RunUpGivesOrderTrackingAndItsPlot) {
  const fs::path dir = temp_dir("runup");
  SyntheticRun run;
  run.steps = 60000;  // 5 s, 1000 -> 6000 rpm
  run.rpm = 1000.0;
  run.rpm_end = 6000.0;
  write_synthetic_log((dir / "log.h5").string(), run);
  const json s = write_run_folder((dir / "log.h5").string(), (dir / "run").string());
  const json& bins = s["order_tracking"];
  // Every 100 rpm bin of 1000-6000 rpm: those below 2400 rpm turn fewer than 4 revolutions by themselves
  // and fit over a wider window.
  ASSERT_EQ(bins.size(), 50u);
  EXPECT_EQ(bins[0]["speed_lo_rpm"].get<double>(), 1000.0);
  for (const json& b : bins) {
    EXPECT_GE(b["revolutions"].get<double>(), 4.0);
    const double mid = b["speed_mean_rpm"].get<double>();
    EXPECT_GE(mid, b["speed_lo_rpm"].get<double>());
    EXPECT_LE(mid, b["speed_hi_rpm"].get<double>());
    // The synthetic 1X is 20 um until t = 1 s (below 2000 rpm), 8 um after: windows that reach across
    // 2000 rpm see both.
    const double lo = b["window_speed_lo_rpm"].get<double>();
    const double hi = b["window_speed_hi_rpm"].get<double>();
    EXPECT_LE(lo, b["speed_lo_rpm"].get<double>() + 1.0);
    EXPECT_GE(hi, b["speed_hi_rpm"].get<double>() - 1.0);
    const double expected = hi < 1999.0 ? 20e-6 : (lo > 2001.0 ? 8e-6 : -1.0);
    if (expected > 0.0) {
      EXPECT_NEAR(b["channels"]["NDEX"]["vib_1x_m"].get<double>(), expected, 0.02 * expected) << mid;
    }
  }
  EXPECT_NEAR(s["speed_max_rpm"].get<double>(), 6000.0, 1.0);
  EXPECT_TRUE(fs::exists(dir / "run" / "plots" / "order_1x.gp"));
  if (s["plots_ok"].get<bool>()) {
    EXPECT_TRUE(fs::exists(dir / "run" / "plots" / "order_1x.png"));
  }
  fs::remove_all(dir);
}

TEST(RunFolder, BeamInRadiansWithCoilCurrents) {
  const fs::path dir = temp_dir("beam");
  LogMetadata m;
  m.name = "beam_levitation";
  m.rig = "beam";
  m.sample_rate_hz = 2000.0;
  m.channel_names = {"THETA"};
  m.displacement_unit = "rad";
  m.clearance_m = 0.02;  // rad
  {
    SampleLogWriter w((dir / "log.h5").string(), m);
    for (std::uint64_t k = 0; k < 4000; ++k) {
      const double t = static_cast<double>(k) / 2000.0;
      const double th = std::fmod(2.0 * kPi * 980.0 / 60.0 * t, 2.0 * kPi);
      TruthRecord tr;
      tr.step = k;
      tr.time_s = t;
      tr.channel_count = 1;
      tr.coil_count = 2;
      tr.displacement_sensor_m[0] = 0.007 * std::cos(th);  // 0.35 Cmin: zone B
      tr.current_A = {1.0 + 0.1 * std::cos(th), 1.0 - 0.1 * std::cos(th)};
      tr.rotor_angle_rad = th;
      tr.speed_rad_s = 2.0 * kPi * 980.0 / 60.0;
      w.append(tr);
    }
  }
  const json s = write_run_folder((dir / "log.h5").string(), (dir / "run").string());
  EXPECT_EQ(s["rig"], "beam");
  EXPECT_EQ(s["displacement_unit"], "rad");
  EXPECT_FALSE(s["api617_applicable"].get<bool>());
  EXPECT_TRUE(s["api617_ok"].get<bool>());
  EXPECT_EQ(s["iso14839_2_zone"], "B");
  EXPECT_EQ(s["windows"][0]["label"], "all");
  EXPECT_NEAR(s["windows"][0]["channels"]["THETA"]["vib_1x_m"].get<double>(), 0.007, 1e-5);
  EXPECT_TRUE(s["stable"].get<bool>());
  std::ifstream gp(dir / "run" / "plots" / "traces.gp");
  const std::string script((std::istreambuf_iterator<char>(gp)), {});
  EXPECT_NE(script.find("coil current"), std::string::npos);
  EXPECT_NE(script.find("THETA"), std::string::npos);
  fs::remove_all(dir);
}

TEST(RunFolder, MissingLogIsAConfigError) {
  EXPECT_THROW(write_run_folder("/nonexistent/log.h5", "/tmp/amb_never"), ConfigError);
}

}  // namespace
}  // namespace amb::monitor
