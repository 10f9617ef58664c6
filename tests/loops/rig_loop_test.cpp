// The rig's per-sample body (subsea_rig/rig_loop.hpp) allocates nothing, driven in-process with its real
// DDS endpoints on the default profiles (configs/dds/qos.xml) against a link played by another process:
// realtime steps (best-effort writes, newest-command hold, the log ring), the playout buffer, the forecast a
// command carries played through a stall (and the watchdog it defers only for a stall), and lockstep steps
// (the reliable control path, waiting for each step's command).
#include "subsea_rig/rig_loop.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <limits>
#include <thread>

#include "core/backend/plant_factory.hpp"
#include "core/dds/app.hpp"
#include "core/dds/log_path.hpp"
#include "tests/loops/loop_peer.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::rig {
namespace {

using namespace std::chrono_literals;

// The link's side: answers every sensor sample with a command for it (realtime: stamped with the step it
// is designed for, as the shore stamps it; lockstep: to apply at the sample's own step, as a one-sample
// loop delay would).
void play_link(const experiment::Experiment& e) {
  dds::Participant p(dds::participant_options(e, e.dds.subsea_domain, "link-peer", ""));
  const std::string profile = dds::control_profile(e.mode);
  dds::Reader<amb::msg::SensorSamplePubSubType> sensor(p, dds::kSensorTopic, profile);
  dds::Writer<amb::msg::ActuatorCommandPubSubType> command(p, dds::kCommandTopic, profile);
  amb::msg::SensorSample s;
  amb::msg::ActuatorCommand c;
  c.rig_id(e.rig_id);
  c.channel_count(1);
  for (;;) {
    sensor.wait(50ms);
    while (sensor.take(s)) {
      c.from_step(s.step());
      c.apply_step(e.mode == "lockstep" ? s.step() : s.step() + static_cast<std::uint64_t>(e.loop_steps));
      c.command_V()[0] = 0.01;
      command.write(c);
    }
  }
}

struct RigUnderTest {
  explicit RigUnderTest(const experiment::Experiment& e)
      : exp(e),
        plant(plant::make_plant(e)),
        dp(dds::participant_options(e, e.dds.subsea_domain, "rig-under-test", "")),
        sensor(dp, dds::kSensorTopic, e.mode),
        command(dp, dds::kCommandTopic, dds::control_profile(e.mode)),
        log(dp, dds::kRigLogTopic, e.rig_id, e.mode),
        loop(exp, *plant, sensor, command, log.batcher()) {}
  /// The next realtime step (k), paced at 2 kHz on its absolute deadline: the peer keeps up on a loaded host.
  RigStep paced_step() {
    if (deadline == 0) deadline = dds::monotonic_ns();
    deadline += 500000;
    while (dds::monotonic_ns() < deadline) std::this_thread::sleep_for(50us);
    return loop.realtime_step(k++, deadline);
  }
  std::int64_t k = 0, deadline = 0;
  experiment::Experiment exp;
  std::unique_ptr<plant::PlantBackend> plant;
  dds::Participant dp;
  dds::ControlWriter<amb::msg::SensorSamplePubSubType> sensor;
  dds::Reader<amb::msg::ActuatorCommandPubSubType> command;
  dds::LogPath<amb::msg::RigLogBatchPubSubType> log;
  RigLoop loop;
};

TEST(RigLoop, RealtimeStepsAllocateNothing) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "realtime", 40);
  e.steps = 100000;
  const Subprocess link = test::start_peer([&] { play_link(e); });
  RigUnderTest rig(e);
  ASSERT_TRUE(rig.sensor.wait_matched(1, 20s));
  ASSERT_TRUE(rig.command.wait_matched(1, 20s));
  const std::int64_t period_ns = 500000;  // 2 kHz: the peer keeps up on a loaded host
  std::int64_t deadline = dds::monotonic_ns();
  std::int64_t k = 0;
  auto run = [&](int steps, std::size_t& allocations) {
    for (int i = 0; i < steps; ++i, ++k) {
      deadline += period_ns;
      while (dds::monotonic_ns() < deadline) std::this_thread::sleep_for(50us);
      test::AllocationCounter counter;
      ASSERT_EQ(rig.loop.realtime_step(k, deadline), RigStep::kOk);
      allocations += counter.count();
    }
  };
  std::size_t warmup = 0, allocations = 0;
  run(200, warmup);
  const std::uint64_t commands_before = rig.log.batcher().records(1);
  run(2000, allocations);
  std::printf("realtime rig loop: %zu allocations in 2000 steps (%zu in the 200 warm-up steps)\n",
              allocations, warmup);
  EXPECT_EQ(allocations, 0u);
  // The steps did the real work: commands came back and were taken, samples and truth were logged.
  EXPECT_GT(rig.log.batcher().records(1) - commands_before, 1000u);
  EXPECT_EQ(rig.loop.counters().step, k);
  EXPECT_GE(rig.log.batcher().records(0), static_cast<std::uint64_t>(k));
}

// The link's side for the playout test: for sample s, by s mod 10,
//   3: no command (step s + L finds its slot empty: missing, the last command held),
//   5: a command that claims to apply at its own sample (refused: not after its from_step),
//   7: the right command, and a stale one (sample s - 6 for step s - 5, long past: late),
//   otherwise: the command for step s + L, which arrives well before its step.
// A realtime link peer's endpoints, and the one-channel command it sends.
struct RealtimePeer {
  explicit RealtimePeer(const experiment::Experiment& e)
      : p(dds::participant_options(e, e.dds.subsea_domain, "link-peer", "")),
        sensor(p, dds::kSensorTopic, "control_realtime"),
        command(p, dds::kCommandTopic, "control_realtime") {
    c.rig_id(e.rig_id);
    c.channel_count(1);
  }
  dds::Participant p;
  dds::Reader<amb::msg::SensorSamplePubSubType> sensor;
  dds::Writer<amb::msg::ActuatorCommandPubSubType> command;
  amb::msg::SensorSample s;
  amb::msg::ActuatorCommand c;
};

void play_scripted_link(const experiment::Experiment& e) {
  RealtimePeer peer(e);
  auto& [p, sensor, command, s, c] = peer;
  const auto L = static_cast<std::uint64_t>(e.loop_steps);
  for (;;) {
    sensor.wait(50ms);
    while (sensor.take(s)) {
      const std::uint64_t k = s.step();
      c.from_step(k);
      c.command_V()[0] = 1e-4 * static_cast<double>(k % 100);
      switch (k % 10) {
        case 3:
          continue;
        case 5:
          c.apply_step(k);
          break;
        default:
          c.apply_step(k + L);
      }
      command.write(c);
      if (k % 10 == 7) {  // as if the command of sample k - 6 had come round again
        c.from_step(k - 6);
        c.apply_step(k - 5);
        command.write(c);
      }
    }
  }
}

TEST(RigLoop, PlayoutAppliesEachCommandAtItsStep) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "realtime", 44);
  e.steps = 100000;
  e.loop_steps = 40;  // 20 ms at 2 kHz: far beyond the peer's answer time even on a loaded host
  const Subprocess link = test::start_peer([&] { play_scripted_link(e); });
  RigUnderTest rig(e);
  ASSERT_TRUE(rig.sensor.wait_matched(1, 20s));
  ASSERT_TRUE(rig.command.wait_matched(1, 20s));
  auto run = [&](int steps) {
    for (int i = 0; i < steps; ++i) ASSERT_EQ(rig.paced_step(), RigStep::kOk);
  };
  run(400);  // discovery settles both ways; every later step has a designed command
  const RigCounters before = rig.loop.counters();
  const std::uint64_t n = 2000;
  run(static_cast<int>(n));
  const RigCounters& c = rig.loop.counters();
  const std::uint64_t on_time = c.on_time_steps - before.on_time_steps;
  const std::uint64_t missing = c.missing_commands - before.missing_commands;
  const std::uint64_t rejected = c.rejected_commands - before.rejected_commands;
  const std::uint64_t late = c.late_commands - before.late_commands;
  std::printf("playout: %llu on time, %llu missing, %llu rejected, %llu late of %llu steps\n",
              static_cast<unsigned long long>(on_time), static_cast<unsigned long long>(missing),
              static_cast<unsigned long long>(rejected), static_cast<unsigned long long>(late),
              static_cast<unsigned long long>(n));
  // Two steps in ten (3 and 5 mod 10) never had a valid command; the rest were on time, up to 1 % lost
  // or late on the loaded host; one refused and one late command per ten samples.
  EXPECT_EQ(on_time + missing, n);
  EXPECT_GE(missing, n / 10 * 2);
  EXPECT_LE(missing, n / 10 * 2 + n / 100);
  EXPECT_GE(rejected + n / 100, n / 10);
  EXPECT_LE(rejected, n / 10 + 1);
  EXPECT_GE(late + n / 100, n / 10);
  EXPECT_LE(late, n / 10 + n / 100);
  EXPECT_EQ(rig.loop.timing().iterations, static_cast<std::uint64_t>(rig.k));
}

// The link's side for the forecast test: every command carries a forecast of 4 steps, entry i worth
// 0.5 + 0.01 i; the commands of samples 10-15 mod 20 are not sent (a stall of six samples), and in every
// other block of 20 the forecast of sample 9 has a NaN in its last entry (the rig must drop that command).
// From sample kLateFrom on every command is late: sample k's says it is from k - L - 42, for step k - 42,
// as a shore and link that lag the rig by a few samples would send them. Every command says the shore
// is synchronized, so that a trip while discovery settles is handed back.
constexpr std::uint64_t kLateFrom = 2800;
constexpr int kForecastSteps = 4;
void play_forecasting_link(const experiment::Experiment& e) {
  RealtimePeer peer(e);
  auto& [p, sensor, command, s, c] = peer;
  c.forecast_steps(kForecastSteps);
  c.status_flags(amb::msg::kCommandSynchronized);
  for (int i = 0; i < kForecastSteps; ++i) c.forecast_V()[static_cast<std::size_t>(i)] = 0.5 + 0.01 * (i + 1);
  for (;;) {
    sensor.wait(50ms);
    while (sensor.take(s)) {
      const std::uint64_t k = s.step();
      const auto L = static_cast<std::uint64_t>(e.loop_steps);
      if (k >= kLateFrom) {
        c.from_step(k - L - 42);
        c.apply_step(k - 42);
        command.write(c);
        continue;
      }
      if (k % 20 >= 10 && k % 20 <= 15) continue;
      c.from_step(k);
      c.apply_step(k + L);
      c.command_V()[0] = 1e-4 * static_cast<double>(k % 100);
      const bool poisoned = k % 40 == 29;
      if (poisoned) c.forecast_V()[kForecastSteps - 1] = std::numeric_limits<double>::quiet_NaN();
      command.write(c);
      if (poisoned) c.forecast_V()[kForecastSteps - 1] = 0.5 + 0.01 * kForecastSteps;
    }
  }
}

TEST(RigLoop, AStallPlaysTheForecastOfTheLastCommandThenHolds) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "realtime", 52);
  e.steps = 100000;
  e.loop_steps = 40;
  e.safety.watchdog_steps = e.loop_steps + 40;  // a margin of 40 steps (20 ms): a host stall beside the
                                                // test suite does not stretch a stall past it
  const int grace = experiment::watchdog_threshold_steps(e) - e.loop_steps;
  const Subprocess link = test::start_peer([&] { play_forecasting_link(e); });
  RigUnderTest rig(e);
  ASSERT_TRUE(rig.sensor.wait_matched(1, 20s));
  ASSERT_TRUE(rig.command.wait_matched(1, 20s));
  std::uint64_t right = 0, wrong = 0, steps = 0;
  auto run = [&](int n, bool check) {
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(rig.paced_step(), RigStep::kOk);
      if (!check) continue;
      const std::int64_t k = rig.k - 1;
      // Step k was designed for sample k - L: sent (its own command), the first four of a stall (the
      // entries of the forecast of the last valid command: sample 9's, or 8's where 9's was poisoned) or
      // the rest (entry 4 held).
      const link::RigCommand& rc = rig.loop.shore_command();
      const std::int64_t s = k - e.loop_steps, phase = s % 20;
      const std::int64_t base = s % 40 >= 20 ? 8 : 9;  // the phase of the last valid command
      const bool stalled = phase > base && phase <= 15;
      const std::int64_t idx = stalled ? std::min<std::int64_t>(phase - base, kForecastSteps) : 0;
      const double want = idx == 0 ? 1e-4 * static_cast<double>(s % 100) : 0.5 + 0.01 * static_cast<double>(idx);
      const bool ok = rc.forecast_index == static_cast<std::uint32_t>(idx) && rc.command_V[0] == want &&
                      rc.from_step == (idx == 0 ? s : s - phase + base);
      (ok ? right : wrong) += 1;
      ++steps;
    }
  };
  run(400, false);
  const RigCounters before = rig.loop.counters();
  std::size_t allocations = 0;
  {
    test::AllocationCounter counter;  // the forecast's path allocates nothing either
    run(2000, true);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  const RigCounters& c = rig.loop.counters();
  const std::uint64_t forecast = c.forecast_steps - before.forecast_steps;
  const std::uint64_t missing = c.missing_commands - before.missing_commands;
  std::printf("forecast playout: %llu steps as scripted, %llu not; %llu from a forecast, %llu missing\n",
              static_cast<unsigned long long>(right), static_cast<unsigned long long>(wrong),
              static_cast<unsigned long long>(forecast), static_cast<unsigned long long>(missing));
  // Six steps in twenty had no command (seven where sample 9's was dropped): four of them played the
  // forecast, the others held its last entry. Up to 2.5 % of the steps may differ on a host loaded by the
  // test suite (a command late). No NaN reached the plant.
  const std::uint64_t slack = steps / 40;
  EXPECT_GE(missing, steps / 40 * 13);
  EXPECT_LE(missing, steps / 40 * 13 + slack);
  EXPECT_GE(c.invalid_commands - before.invalid_commands + 1, steps / 40);
  EXPECT_GE(forecast + slack, steps / 20 * 4);
  EXPECT_LE(forecast, steps / 20 * 4 + slack);
  EXPECT_LE(wrong, slack);
  EXPECT_EQ(c.safety.watchdog_trips, before.safety.watchdog_trips);
  EXPECT_EQ(rig.loop.supervisor().mode(), safety::RigMode::kShore);

  // Then only late commands: their ages (L + 42) stay within threshold + forecast (L + 40 + 4), but the
  // rig goes without its designed commands for good, so the forecast stops deferring the watchdog after
  // F + grace such steps.
  run(static_cast<int>(kLateFrom) - static_cast<int>(rig.k), false);
  const std::uint64_t trips = rig.loop.counters().safety.watchdog_trips;
  ASSERT_EQ(rig.loop.supervisor().mode(), safety::RigMode::kShore);
  int tripped_after = -1;
  for (int i = 0; i < 400 && tripped_after < 0; ++i) {
    run(1, false);
    if (rig.loop.counters().safety.watchdog_trips > trips) tripped_after = i;
  }
  std::printf("late commands only: the watchdog tripped %d steps after the first of them was due\n",
              tripped_after - e.loop_steps);
  ASSERT_GE(tripped_after, 0) << "late commands kept the forecast standing in for the designed loop";
  EXPECT_GE(tripped_after, e.loop_steps + kForecastSteps + grace - 5);
  EXPECT_LE(tripped_after, e.loop_steps + kForecastSteps + grace + 20);
  EXPECT_EQ(rig.loop.supervisor().mode(), safety::RigMode::kFallback);
}

TEST(RigLoop, LockstepStepsAllocateNothing) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "lockstep", 42);
  e.steps = 100000;
  const Subprocess link = test::start_peer([&] { play_link(e); });
  RigUnderTest rig(e);
  ASSERT_TRUE(rig.sensor.wait_matched(1, 20s));
  ASSERT_TRUE(rig.command.wait_matched(1, 20s));
  std::int64_t k = 0;
  auto run = [&](int steps, std::size_t& allocations) {
    for (int i = 0; i < steps; ++i, ++k) {
      test::AllocationCounter counter;
      ASSERT_TRUE(rig.loop.publish_sample(k));
      const auto give_up = std::chrono::steady_clock::now() + 10s;
      RigLoop::Take t;
      while ((t = rig.loop.take_command_for(k)) == RigLoop::Take::kNotYet) {
        ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "no command for step " << k;
        rig.command.wait(10ms);
      }
      ASSERT_EQ(t, RigLoop::Take::kHave);
      ASSERT_EQ(rig.loop.apply_and_step(k), RigStep::kOk);
      allocations += counter.count();
    }
  };
  std::size_t warmup = 0, allocations = 0;
  run(200, warmup);
  run(1000, allocations);
  std::printf("lockstep rig loop: %zu allocations in 1000 steps (%zu in the 200 warm-up steps)\n",
              allocations, warmup);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(rig.loop.counters().step, k);
}

}  // namespace
}  // namespace amb::rig
