// HDF5 sample log: round trip, reading by h5py, a killed writer, completeness.
#include "core/monitor/sample_log.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/util/error.hpp"
#include "core/util/subprocess.hpp"
#include "tests/monitor/test_files.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::monitor {
namespace {

namespace fs = std::filesystem;
using test::run_python;
using test::temp_dir;

LogMetadata rotor_meta() {
  LogMetadata m;
  m.name = "unit_test_run";
  m.rig = "rotor";
  m.mode = "lockstep";
  m.sample_rate_hz = 12000.0;
  m.duration_s = 1.5;
  m.configured_delay_s = 8.0 / 12000.0;
  m.loop_steps = 8;
  m.expected_steps = 100;
  m.channel_names = {"NDEX", "NDEY", "DEX", "DEY"};
  m.clearance_m = 250e-6;
  m.displacement_unit = "m";
  m.sensor_gain_V_per_unit = 8000.0;
  m.windows = {{"regulator_off", 0.0, 1.0}, {"regulator_on", 1.0, 1.5}};
  m.config_toml = "name = \"unit_test_run\"\n[link]\ncable_length_km = 20\n";
  return m;
}

SensorRecord sensor(std::uint64_t step) {
  SensorRecord r;
  r.rig_id = 1;
  r.step = step;
  r.stamp_ns = static_cast<std::int64_t>(step) * 83333;
  r.channel_count = 4;
  for (int k = 0; k < 4; ++k) r.sensor_V[k] = 0.001 * static_cast<double>(step) + k;
  r.speed_rad_s = 628.3;
  r.rotor_angle_rad = std::fmod(0.05 * static_cast<double>(step), 6.283);
  r.status_flags = step % 3;
  r.link_delay_ns = 333333;
  r.last_applied_from_step = step >= 9 ? step - 9 : UINT64_MAX;
  return r;
}

TEST(SampleLog, RoundTripOfEveryStreamAndTheMetadata) {
  const fs::path dir = temp_dir("roundtrip");
  const std::string path = (dir / "log.h5").string();
  const LogMetadata meta = rotor_meta();
  {
    SampleLogWriter w(path, meta, {.chunk_records = 16});
    for (std::uint64_t k = 0; k < 100; ++k) {
      w.append(Stream::kSensorSubsea, sensor(k));
      SensorRecord s = sensor(k);
      s.link_delay_ns = 1000 + static_cast<std::int64_t>(k);
      w.append(Stream::kSensorShore, s);
      CommandRecord c;
      c.from_step = k;
      c.apply_step = k + 8;
      c.channel_count = 4;
      c.command_V = {0.1, 0.2, 0.3, static_cast<double>(k)};
      w.append(Stream::kCommandShore, c);
      TruthRecord t;
      t.step = k;
      t.time_s = static_cast<double>(k) / 12000.0;
      t.channel_count = 4;
      t.displacement_sensor_m[2] = 1e-6 * static_cast<double>(k);
      t.contact = k == 50 ? 1 : 0;
      t.touchdown_events = k >= 50 ? 1 : 0;
      t.applied_from_step = k >= 10 ? k - 10 : UINT64_MAX;
      t.applied_apply_step = k >= 10 ? k : UINT64_MAX;
      t.newest_from_step = k >= 8 ? k - 8 : UINT64_MAX;
      t.wake_late_ns = 1000 + static_cast<std::int64_t>(k);
      w.append(t);
    }
    const LoopTimingRecord timing{1000, 3, 1e-6, 2e-6, 3e-6, 4e-6, 5e-6, 6e-6, 7e-6, 8e-6};
    RigStatusRecord rs{1, 10, 2, 0, 1, 2, 0, 1.5e-5};
    rs.on_time_steps = 90;
    rs.rejected_commands = 4;
    rs.timing = timing;
    w.append(rs);
    ControllerStatusRecord cs{1, 10, 3, 8, 99, 0, 1, 2e-5, 1e-5};
    cs.measured_loop_delay_steps = 10;
    cs.delay_departures = 2;
    cs.timing = timing;
    cs.timing.cost_max_s = 9e-6;
    w.append(cs);
    LinkStatsRecord ls{1, 1, 100, 99, 1, 0, 1e-4, 2e-4, 3e-4, 1e-4};
    ls.timing = timing;
    ls.timing.wake_p99_s = 2.5e-6;
    w.append(ls);
    w.append(LinkSampleRecord{1, 0, 7, 333333, 0, 1});
    w.append(make_event(1.0, 12000, "regulator_on", 1.0, "displacement regulator"));
    EXPECT_EQ(w.count(Stream::kSensorShore), 100u);
  }
  SampleLogReader r(path);
  const LogMetadata m = r.metadata();
  EXPECT_EQ(m.name, meta.name);
  EXPECT_EQ(m.rig, "rotor");
  EXPECT_EQ(m.mode, "lockstep");
  EXPECT_DOUBLE_EQ(m.sample_rate_hz, 12000.0);
  EXPECT_DOUBLE_EQ(m.duration_s, 1.5);
  EXPECT_DOUBLE_EQ(m.configured_delay_s, meta.configured_delay_s);
  EXPECT_EQ(m.loop_steps, 8);
  EXPECT_EQ(m.expected_steps, 100u);
  EXPECT_EQ(m.channel_names, meta.channel_names);
  EXPECT_DOUBLE_EQ(m.clearance_m, 250e-6);
  EXPECT_EQ(m.displacement_unit, "m");
  EXPECT_DOUBLE_EQ(m.sensor_gain_V_per_unit, 8000.0);
  ASSERT_EQ(m.windows.size(), 2u);
  EXPECT_EQ(m.windows[1].label, "regulator_on");
  EXPECT_DOUBLE_EQ(m.windows[1].t0_s, 1.0);
  EXPECT_EQ(m.config_toml, meta.config_toml);

  const auto sub = r.sensor(Stream::kSensorSubsea);
  ASSERT_EQ(sub.size(), 100u);
  for (std::uint64_t k = 0; k < 100; ++k) {
    const SensorRecord e = sensor(k);
    EXPECT_EQ(sub[k].step, k);
    EXPECT_EQ(sub[k].stamp_ns, e.stamp_ns);
    EXPECT_EQ(sub[k].sensor_V, e.sensor_V);
    EXPECT_EQ(sub[k].rotor_angle_rad, e.rotor_angle_rad);
    EXPECT_EQ(sub[k].status_flags, e.status_flags);
    EXPECT_EQ(sub[k].last_applied_from_step, e.last_applied_from_step);
  }
  EXPECT_EQ(r.sensor(Stream::kSensorShore)[42].link_delay_ns, 1042);
  EXPECT_EQ(r.command(Stream::kCommandShore)[99].command_V[3], 99.0);
  EXPECT_EQ(r.command(Stream::kCommandShore)[99].apply_step, 107u);
  EXPECT_EQ(r.command(Stream::kCommandSubsea).size(), 0u);
  EXPECT_EQ(r.truth()[50].contact, 1);
  EXPECT_DOUBLE_EQ(r.truth()[77].displacement_sensor_m[2], 77e-6);
  EXPECT_DOUBLE_EQ(r.rig_status().at(0).max_step_compute_s, 1.5e-5);
  EXPECT_EQ(r.controller_status().at(0).loop_delay_steps, 8u);
  EXPECT_EQ(r.link_stats().at(0).dropped, 1u);
  EXPECT_EQ(r.link_sample().at(0).duplicated, 1);
  const TruthRecord t55 = r.truth()[55];
  EXPECT_EQ(t55.applied_from_step, 45u);
  EXPECT_EQ(t55.applied_apply_step, 55u);
  EXPECT_EQ(t55.newest_from_step, 47u);
  EXPECT_EQ(t55.wake_late_ns, 1055);
  EXPECT_EQ(r.truth()[5].applied_apply_step, UINT64_MAX);
  std::vector<TruthTiming> timing_rows(3);
  r.read_truth_timing(8, timing_rows);  // only the timing members
  EXPECT_EQ(timing_rows[2].step, 10u);
  EXPECT_EQ(timing_rows[2].applied_apply_step, 10u);
  EXPECT_EQ(timing_rows[0].applied_from_step, UINT64_MAX);
  EXPECT_EQ(timing_rows[0].newest_from_step, 0u);
  EXPECT_EQ(timing_rows[1].wake_late_ns, 1009);
  EXPECT_DOUBLE_EQ(timing_rows[1].time_s, 9.0 / 12000.0);
  EXPECT_TRUE(r.has_member(Stream::kTruth, "wake_late_ns"));
  EXPECT_FALSE(r.has_member(Stream::kTruth, "no_such_member"));
  const RigStatusRecord rs = r.rig_status().at(0);
  EXPECT_EQ(rs.on_time_steps, 90u);
  EXPECT_EQ(rs.rejected_commands, 4u);
  EXPECT_EQ(rs.timing.iterations, 1000u);
  EXPECT_EQ(rs.timing.behind_schedule, 3u);
  EXPECT_EQ(rs.timing.wake_p999_s, 3e-6);
  EXPECT_EQ(rs.timing.cost_max_s, 8e-6);
  const ControllerStatusRecord cs = r.controller_status().at(0);
  EXPECT_EQ(cs.measured_loop_delay_steps, 10);
  EXPECT_EQ(cs.delay_departures, 2u);
  EXPECT_EQ(cs.timing.cost_max_s, 9e-6);
  EXPECT_EQ(cs.timing.wake_p50_s, 1e-6);
  EXPECT_EQ(r.link_stats().at(0).timing.wake_p99_s, 2.5e-6);
  EXPECT_EQ(r.link_stats().at(0).timing.cost_p999_s, 7e-6);
  EXPECT_EQ(m.cable_loop_steps, 8);  // not set: the writer stores loop_steps
  EXPECT_EQ(m.jitter_budget_steps, 0);
  ASSERT_EQ(r.events().size(), 1u);
  EXPECT_EQ(r.events()[0].kind_view(), "regulator_on");
  EXPECT_EQ(r.events()[0].text_view(), "displacement regulator");

  std::vector<SensorRecord> part(10);
  r.read(Stream::kSensorSubsea, 45, part);
  EXPECT_EQ(part[0].step, 45u);
  EXPECT_THROW(r.read(Stream::kSensorSubsea, 95, part), std::out_of_range);
  std::vector<std::uint64_t> seq(100);
  r.read_sequence(Stream::kCommandShore, 0, seq);
  EXPECT_EQ(seq[63], 63u);

  // h5py sees structured arrays with the record's field names, and the attributes.
  std::string out;
  const int rc = run_python(dir, R"(
import h5py, numpy as np, sys
f = h5py.File(sys.argv[1] + '/log.h5', 'r')
s = f['sensor_subsea'][:]
assert s.shape == (100,), s.shape
assert s['sensor_V'].shape == (100, 8), s['sensor_V'].shape
assert np.allclose(s['sensor_V'][:, 1], 0.001 * np.arange(100) + 1)
assert (s['step'] == np.arange(100)).all()
t = f['truth'][:]
assert abs(t['displacement_sensor_m'][77, 2] - 77e-6) < 1e-18
assert t['contact'][50] == 1
assert t['applied_apply_step'][55] == 55 and t['newest_from_step'][55] == 47 and t['wake_late_ns'][55] == 1055
rs = f['rig_status'][:]
assert rs['timing_iterations'][0] == 1000 and rs['timing_behind_schedule'][0] == 3, rs.dtype
assert rs['timing_wake_p999_s'][0] == 3e-6 and rs['on_time_steps'][0] == 90
cs = f['controller_status'][:]
assert cs['timing_cost_max_s'][0] == 9e-6 and cs['measured_loop_delay_steps'][0] == 10
assert f['link_stats'][:]['timing_wake_p99_s'][0] == 2.5e-6
assert 'last_applied_from_step' in f['sensor_subsea'].dtype.names
assert int(f.attrs['cable_loop_steps']) == 8 and int(f.attrs['jitter_budget_steps']) == 0
e = f['events'][:]
assert e['kind'][0] == b'regulator_on', e['kind'][0]
a = f.attrs
assert a['name'] == b'unit_test_run', a['name']
assert list(a['channel_names']) == [b'NDEX', b'NDEY', b'DEX', b'DEY'], a['channel_names']
assert float(a['sample_rate_hz']) == 12000.0
w = f['windows'][:]
assert w['label'][1] == b'regulator_on' and w['t0_s'][1] == 1.0
assert f['config_resolved_toml'][()].decode().startswith('name = ')
for name in ['sensor_subsea', 'sensor_shore', 'command_shore', 'command_subsea', 'truth', 'rig_status',
             'controller_status', 'link_stats', 'link_sample', 'events']:
    assert name in f, name
    assert f[name].chunks == (16,), (name, f[name].chunks)
print('h5py ok')
)",
                            dir.string(), &out);
  if (rc == -1) GTEST_SKIP() << "/usr/bin/python3 with h5py and numpy is not available (python3-h5py)";
  EXPECT_EQ(rc, 0) << out;
  fs::remove_all(dir);
}

TEST(SampleLog, KilledWriterLeavesAFileReadableUpToTheLastFlush) {
  const fs::path dir = temp_dir("killed");
  const std::string path = (dir / "log.h5").string();
  int pipefd[2];
  ASSERT_EQ(::pipe(pipefd), 0);
  amb::Subprocess writer = amb::Subprocess::fork_function([&]() -> int {
    // Child: 10000 records (several chunks of 4096), flush, 1000 more that stay in the buffer, then
    // wait to be killed.
    ::close(pipefd[0]);
    SampleLogWriter w(path, rotor_meta());
    for (std::uint64_t k = 0; k < 10000; ++k) w.append(Stream::kSensorShore, sensor(k));
    w.append(make_event(0.5, 6000, "before_flush", 1.0));
    w.flush();
    for (std::uint64_t k = 10000; k < 11000; ++k) w.append(Stream::kSensorShore, sensor(k));
    const char c = 'x';
    if (::write(pipefd[1], &c, 1) != 1) return 3;
    for (;;) ::pause();
  });
  ::close(pipefd[1]);
  char c = 0;
  ASSERT_EQ(::read(pipefd[0], &c, 1), 1);
  ::close(pipefd[0]);
  writer.kill(SIGKILL);
  const int status = writer.wait();
  ASSERT_TRUE(WIFSIGNALED(status));

  SampleLogReader r(path);
  const auto s = r.sensor(Stream::kSensorShore);
  ASSERT_EQ(s.size(), 10000u);
  EXPECT_EQ(s.back().step, 9999u);
  EXPECT_EQ(s.back().sensor_V, sensor(9999).sensor_V);
  EXPECT_EQ(r.events().size(), 1u);
  EXPECT_EQ(r.metadata().name, "unit_test_run");

  std::string out;
  const int rc = run_python(dir, R"(
import h5py, sys
f = h5py.File(sys.argv[1] + '/log.h5', 'r')
s = f['sensor_shore'][:]
assert s.shape == (10000,), s.shape
assert s['step'][-1] == 9999
print('h5py ok')
)",
                            dir.string(), &out);
  if (rc == -1) GTEST_SKIP() << "/usr/bin/python3 with h5py is not available (python3-h5py)";
  EXPECT_EQ(rc, 0) << out;
  fs::remove_all(dir);
}

TEST(SampleLog, AppendBetweenChunkWritesDoesNotAllocate) {
  const fs::path dir = temp_dir("alloc");
  SampleLogWriter w((dir / "log.h5").string(), rotor_meta(), {.chunk_records = 1000});
  const SensorRecord s = sensor(1);
  w.append(Stream::kSensorShore, s);  // first append
  amb::test::AllocationCounter counter;
  for (int i = 0; i < 998; ++i) w.append(Stream::kSensorShore, s);  // stays below one chunk
  EXPECT_EQ(counter.count(), 0u);
  w.close();
  EXPECT_FALSE(w.is_open());
  fs::remove_all(dir);
}

// The chunk indexes grow with the run; the metadata cache that holds their nodes must not. 6000 chunks
// per stream on two streams make indexes of about 190 nodes (~400 KB on disk): an uncapped cache keeps
// them all, the default one stays within its size.
TEST(SampleLog, MetadataCacheStaysWithinItsSizeHoweverManyChunks) {
  const fs::path dir = temp_dir("mdc");
  auto fill = [&](const SampleLogOptions& o) {
    SampleLogWriter w((dir / "log.h5").string(), rotor_meta(), o);
    std::size_t peak = 0;
    for (std::uint64_t k = 0; k < 6000 * o.chunk_records; ++k) {
      w.append(Stream::kSensorSubsea, sensor(k));
      w.append(Stream::kSensorShore, sensor(k));
      if (k % 4000 == 3999) {
        w.flush();
        peak = std::max(peak, w.metadata_cache_bytes());
      }
    }
    EXPECT_EQ(w.count(Stream::kSensorShore), 6000 * o.chunk_records);
    return peak;
  };
  const SampleLogOptions capped{.chunk_records = 4};
  const std::size_t capped_peak = fill(capped);
  EXPECT_LE(capped_peak, capped.metadata_cache_bytes);
  const std::size_t uncapped_peak = fill({.chunk_records = 4, .metadata_cache_bytes = 16 << 20});
  EXPECT_GT(uncapped_peak, 2 * capped.metadata_cache_bytes)
      << "the indexes did not grow: test proves nothing";
  SampleLogReader r((dir / "log.h5").string());
  EXPECT_EQ(r.count(Stream::kSensorSubsea), 24000u);
  EXPECT_THROW(SampleLogWriter((dir / "x.h5").string(), rotor_meta(), {.metadata_cache_bytes = 1000}),
               ConfigError);
  fs::remove_all(dir);
}

TEST(SampleLog, BadPathsAreConfigErrors) {
  EXPECT_THROW(SampleLogWriter("/nonexistent_dir/x/log.h5", rotor_meta()), ConfigError);
  EXPECT_THROW(SampleLogReader("/nonexistent_dir/log.h5"), ConfigError);
  const fs::path dir = temp_dir("bad");
  std::ofstream(dir / "not_h5.h5") << "hello";
  try {
    SampleLogReader r((dir / "not_h5.h5").string());
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("not_h5.h5"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Completeness, InjectedGapsAndDuplicates) {
  std::vector<SensorRecord> r;
  for (std::uint64_t k = 0; k < 1000; ++k) {
    if ((k >= 100 && k < 110) || k == 500 || k == 501 || k == 900) continue;  // 3 gaps, 13 missing
    r.push_back(sensor(k));
  }
  r.push_back(sensor(42));  // duplicate
  Completeness c = completeness(r);
  EXPECT_EQ(c.expected, 1000u);
  EXPECT_EQ(c.logged, 987u);
  EXPECT_EQ(c.missing, 13u);
  EXPECT_EQ(c.gaps, 3u);
  EXPECT_EQ(c.duplicates, 1u);
  // A lost tail is seen only against the expected count.
  c = completeness(r, 1200);
  EXPECT_EQ(c.expected, 1200u);
  EXPECT_EQ(c.gaps, 4u);
  EXPECT_EQ(c.missing, 213u);
  // Commands count by from_step.
  std::vector<CommandRecord> cmd(5);
  for (std::uint64_t k = 0; k < 5; ++k) cmd[k].from_step = k == 3 ? 7 : k;
  c = completeness(cmd);
  EXPECT_EQ(c.expected, 8u);
  EXPECT_EQ(c.logged, 5u);
  EXPECT_EQ(c.gaps, 2u);  // 3 and 5..6
  // A complete stream.
  std::vector<TruthRecord> t(10);
  for (std::uint64_t k = 0; k < 10; ++k) t[k].step = 9 - k;
  c = completeness(t);
  EXPECT_EQ(c.expected, 10u);
  EXPECT_EQ(c.logged, 10u);
  EXPECT_EQ(c.gaps, 0u);
  EXPECT_EQ(completeness(std::span<const TruthRecord>{}).expected, 0u);
}

}  // namespace
}  // namespace amb::monitor
