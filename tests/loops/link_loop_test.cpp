// The link's per-sample body (link_emulator/link_loop.hpp) allocates nothing, driven in-process with its
// four real DDS endpoints on the default profiles against a rig and a shore played by another process:
// realtime (the reception listeners on Fast DDS's receive threads: take, decide, hand over, and the
// release passes the arrivals carry: delay lines, writes, events into the log ring, statistics and timing
// snapshots; the backstop thread: sleep to its deadline, the same pass), counted on both kinds of thread,
// with the releases timed by the backstop (2 kHz, the default carry_max_interval_s) and carried by the
// arrivals; and lockstep serving (LockstepLink, one command per rig step). The plans that decide who
// releases when (realtime_pacing.hpp) are checked on synthetic clocks.
#include "link_emulator/link_loop.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "core/dds/app.hpp"
#include "core/dds/log_path.hpp"
#include "tests/loops/loop_peer.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::linkemu {
namespace {

using namespace std::chrono_literals;

// The rig (a sample every 500 us in the subsea domain, commands taken) and the shore (every sample
// answered in the shore domain). Lockstep: the rig sends sample k once the command for step k - L came.
void play_rig_and_shore(const experiment::Experiment& e) {
  dds::Participant subsea(dds::participant_options(e, e.dds.subsea_domain, "rig-peer", ""));
  dds::Participant shore(dds::participant_options(e, e.dds.shore_domain, "shore-peer", ""));
  const std::string profile = dds::control_profile(e.mode);
  dds::Writer<amb::msg::SensorSamplePubSubType> rig_sensor(subsea, dds::kSensorTopic, profile);
  dds::Reader<amb::msg::ActuatorCommandPubSubType> rig_command(subsea, dds::kCommandTopic, profile);
  dds::Reader<amb::msg::SensorSamplePubSubType> shore_sensor(shore, dds::kSensorTopic, profile);
  dds::Writer<amb::msg::ActuatorCommandPubSubType> shore_command(shore, dds::kCommandTopic, profile);
  while (rig_sensor.matched() < 1 || shore_command.matched() < 1) std::this_thread::sleep_for(10ms);
  std::this_thread::sleep_for(200ms);
  amb::msg::SensorSample s, in;
  amb::msg::ActuatorCommand c, out;
  s.rig_id(e.rig_id);
  s.channel_count(1);
  c.rig_id(e.rig_id);
  c.channel_count(1);
  std::int64_t applied = -1;
  for (std::uint64_t k = 0;; ++k) {
    if (e.mode == "lockstep") {
      // Step k waits for its command (the link resolves steps below the loop delay at once).
      while (applied < static_cast<std::int64_t>(k) - 1) {
        rig_command.wait(5ms);
        while (rig_command.take(out)) applied = static_cast<std::int64_t>(out.apply_step());
        while (shore_sensor.take(in)) {
          c.from_step(in.step());
          c.stamp_ns(in.stamp_ns());
          shore_command.write(c);
        }
      }
    }
    s.step(k);
    s.stamp_ns(e.mode == "lockstep" ? static_cast<std::int64_t>(k) * 83333 : dds::monotonic_ns());
    rig_sensor.write(s);
    if (e.mode != "lockstep") {
      std::this_thread::sleep_for(500us);
      while (shore_sensor.take(in)) {
        c.from_step(in.step());
        c.stamp_ns(dds::monotonic_ns());
        shore_command.write(c);
      }
      while (rig_command.take(out)) {
      }
    }
  }
}

struct LinkUnderTest {
  explicit LinkUnderTest(const experiment::Experiment& e)
      : exp(e),
        subsea(dds::participant_options(e, e.dds.subsea_domain, "link-subsea", "")),
        shore(dds::participant_options(e, e.dds.shore_domain, "link-shore", "")),
        sensor_in(subsea, dds::kSensorTopic, dds::control_profile(e.mode), false),
        command_out(subsea, dds::kCommandTopic, e.mode),
        sensor_out(shore, dds::kSensorTopic, e.mode),
        command_in(shore, dds::kCommandTopic, dds::control_profile(e.mode), false),
        log(shore, dds::kLinkLogTopic, e.rig_id, e.mode),
        loop(exp, sensor_in, sensor_out, command_in, command_out, log.batcher()) {}
  bool matched() {
    return sensor_in.wait_matched(1, 20s) && command_out.wait_matched(1, 20s) &&
           sensor_out.wait_matched(1, 20s) && command_in.wait_matched(1, 20s);
  }
  experiment::Experiment exp;
  dds::Participant subsea, shore;
  dds::Reader<amb::msg::SensorSamplePubSubType> sensor_in;
  dds::ControlWriter<amb::msg::ActuatorCommandPubSubType> command_out;
  dds::ControlWriter<amb::msg::SensorSamplePubSubType> sensor_out;
  dds::Reader<amb::msg::ActuatorCommandPubSubType> command_in;
  dds::LogPath<amb::msg::LinkSampleBatchPubSubType> log;
  LinkLoop loop;
};

// Runs the realtime link 2.3 s against the peers and checks that neither its backstop thread nor its
// reception callbacks (with the release passes they carry) allocate; `path` is the release path that must
// have made most of the releases (0 on arrival, 1 the backstop).
void expect_realtime_allocates_nothing(experiment::Experiment e, double carry_max_interval_s, int path) {
  e.link.realtime.carry_max_interval_s = carry_max_interval_s;
  const Subprocess peers = test::start_peer([&] { play_rig_and_shore(e); });
  LinkUnderTest link(e);
  ASSERT_TRUE(link.matched());
  // The receptions run on Fast DDS's threads: the loop counts their allocations inside each callback.
  link.loop.set_reception_allocation_probe(&test::thread_allocation_count);
  link.loop.realtime_start(dds::monotonic_ns());
  auto iterate = [&](std::chrono::milliseconds how_long, std::size_t& allocations) {
    const auto until = std::chrono::steady_clock::now() + how_long;
    while (std::chrono::steady_clock::now() < until) {
      test::AllocationCounter counter;
      ASSERT_TRUE(link.loop.realtime_iteration());
      allocations += counter.count();
    }
  };
  std::size_t warmup = 0, allocations = 0;
  iterate(300ms, warmup);
  link.loop.realtime_stop();  // the counters belong to the release side while the listeners run
  const PacingCounters before = link.loop.pacing();
  const std::size_t rx_before = link.loop.reception_allocations();
  const std::uint64_t callbacks_before = link.loop.reception_callbacks();
  link.loop.realtime_start(dds::monotonic_ns());
  iterate(2000ms, allocations);
  link.loop.realtime_stop();
  const PacingCounters& after = link.loop.pacing();
  const std::uint64_t released = after.released - before.released;
  const std::uint64_t on_path =
      after.released_by[static_cast<std::size_t>(path)] - before.released_by[static_cast<std::size_t>(path)];
  const std::size_t rx_allocations = link.loop.reception_allocations() - rx_before;
  const std::uint64_t callbacks = link.loop.reception_callbacks() - callbacks_before;
  std::printf(
      "realtime link (carry_max_interval_s %g): backstop thread %zu allocations, %zu while warming up; "
      "reception callbacks %zu allocations in %llu callbacks, %zu while warming up; %llu messages released, "
      "%llu on arrival, %llu by the backstop\n",
      carry_max_interval_s, allocations, warmup, rx_allocations, static_cast<unsigned long long>(callbacks),
      rx_before, static_cast<unsigned long long>(released),
      static_cast<unsigned long long>(after.released_by[0] - before.released_by[0]),
      static_cast<unsigned long long>(after.released_by[1] - before.released_by[1]));
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(rx_allocations, 0u);
  // The peer sends 4000 messages each way in 2 s when the host lets it; on a loaded 2-core host it managed
  // 3500 in all, so the bounds only ask for real traffic.
  EXPECT_GT(callbacks, 1000u);  // the listeners, not the backstop, took the samples
  EXPECT_GT(released, 1000u);   // both directions carried traffic
  EXPECT_GT(2 * on_path, released) << "most releases on path " << path;
  LinkSnapshot s;
  link.loop.stats_box().read(s);
  EXPECT_GT(s.seq, 10u);  // the 100 ms snapshots reached the box
  EXPECT_GT(s.direction[1].forwarded, 100u);
  EXPECT_GT(s.timing.iterations, 100u);  // the release passes were timed
  EXPECT_EQ(s.timing.wake.count(), s.timing.iterations);
  EXPECT_EQ(link.loop.path_timing(0).iterations + link.loop.path_timing(1).iterations,
            link.loop.timing().iterations);
}

TEST(LinkLoop, RealtimeTimedReleasesAllocateNothing) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  // 2 kHz: the arrivals come 500 us apart, above the default carry_max_interval_s: the backstop times
  // the releases.
  const experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "realtime", 46);
  expect_realtime_allocates_nothing(e, e.link.realtime.carry_max_interval_s, 1);
}

TEST(LinkLoop, RealtimeReleasesOnArrivalAllocateNothing) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  // Arrivals up to 2 ms apart carry: the reception threads make the releases.
  const experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "realtime", 47);
  expect_realtime_allocates_nothing(e, 2e-3, 0);
}

constexpr std::int64_t kUs = 1000;

TEST(ReleasePlan, ArrivalsCarryWhatIsDueBeforeTheMidpointToTheNextOne) {
  const std::int64_t now = 1000000 * kUs;
  // Uplink just arrived, 83 us apart; downlink arrived 60 us ago, 83 us apart: next carrier in 23 us.
  const std::array<CarrierState, 2> c{CarrierState{now, 83 * kUs}, CarrierState{now - 60 * kUs, 83 * kUs}};
  ReleasePlan p = plan_release(now, c, 125 * kUs, 7 * kUs);
  EXPECT_TRUE(p.carried);
  EXPECT_EQ(p.release_until_ns, now + 23 * kUs / 2);
  // Only the uplink carries (the downlink too slow): the midpoint to its next callback, 83 us away.
  p = plan_release(now, {CarrierState{now, 83 * kUs}, CarrierState{now - 60 * kUs, 500 * kUs}}, 125 * kUs,
                   7 * kUs);
  EXPECT_TRUE(p.carried);
  EXPECT_EQ(p.release_until_ns, now + 83 * kUs / 2);
  // A carrier that is overdue (expected 10 us ago, not stale): it may come at any moment, so only what is
  // due now goes.
  p = plan_release(now, {CarrierState{now - 93 * kUs, 83 * kUs}, CarrierState{}}, 125 * kUs, 7 * kUs);
  EXPECT_TRUE(p.carried);
  EXPECT_EQ(p.release_until_ns, now);
  // Stale (last callback more than kCarrierStaleIntervals intervals ago), too slow, unmeasured, or carrying
  // off: the timed rule, due within the wake lead.
  for (const auto& cs : {std::array<CarrierState, 2>{CarrierState{now - 400 * kUs, 83 * kUs}, CarrierState{}},
                         std::array<CarrierState, 2>{CarrierState{now, 500 * kUs}, CarrierState{now, 0}}}) {
    p = plan_release(now, cs, 125 * kUs, 7 * kUs);
    EXPECT_FALSE(p.carried);
    EXPECT_EQ(p.release_until_ns, now + 7 * kUs);
  }
  EXPECT_FALSE(plan_release(now, c, 0, 7 * kUs).carried);
}

TEST(ReleasePlan, BackstopSleepsAGraceBehindCarriedReleasesAndToEachTimedOne) {
  const std::int64_t now = 1000000 * kUs, stats = now + 100000 * kUs, grace = 1000 * kUs;
  // Carried: it looks once per grace after the next due time, and only a message due before that next
  // due time (before deadline - grace) makes a reception post.
  BackstopPlan b = plan_backstop(now, now + 40 * kUs, stats, true, 7 * kUs, grace);
  EXPECT_EQ(b.deadline_ns, now + 40 * kUs + grace);
  EXPECT_EQ(b.post_before_ns, now + 40 * kUs);
  // Carried with nothing due (delay 0): a grace from now.
  b = plan_backstop(now, kNothingDue, stats, true, 7 * kUs, grace);
  EXPECT_EQ(b.deadline_ns, now + grace);
  EXPECT_EQ(b.post_before_ns, now);
  // Timed: to the release, early by the wake lead; a message due before it posts.
  b = plan_backstop(now, now + 40 * kUs, stats, false, 7 * kUs, grace);
  EXPECT_EQ(b.deadline_ns, now + 33 * kUs);
  EXPECT_EQ(b.post_before_ns, now + 40 * kUs);
  // Nothing due before the statistics snapshot: to the snapshot, either way.
  b = plan_backstop(now, kNothingDue, stats, false, 7 * kUs, grace);
  EXPECT_EQ(b.deadline_ns, stats);
  EXPECT_EQ(b.post_before_ns, stats);
  b = plan_backstop(now, stats - 10 * kUs, stats, true, 7 * kUs, grace);
  EXPECT_EQ(b.deadline_ns, stats);
  EXPECT_EQ(b.post_before_ns, stats - grace);
}

TEST(LinkLoop, LockstepServingAllocatesNothing) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "lockstep", 48);
  e.steps = 1000000;
  const Subprocess peers = test::start_peer([&] { play_rig_and_shore(e); });
  LinkUnderTest link(e);
  ASSERT_TRUE(link.matched());
  auto serve = [&](std::int64_t steps, std::size_t& allocations) {
    const std::int64_t until = link.loop.resolved_steps() + steps;
    const auto give_up = std::chrono::steady_clock::now() + 60s;
    while (link.loop.resolved_steps() < until) {
      ASSERT_LT(std::chrono::steady_clock::now(), give_up)
          << "the lockstep loop stopped at step " << link.loop.resolved_steps();
      test::AllocationCounter counter;
      link.loop.lockstep_serve(10000000);
      allocations += counter.count();
    }
  };
  std::size_t warmup = 0, allocations = 0;
  serve(200, warmup);
  serve(1000, allocations);
  std::printf("lockstep link loop: %zu allocations in 1000 resolved steps (%zu while warming up)\n",
              allocations, warmup);
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace amb::linkemu
