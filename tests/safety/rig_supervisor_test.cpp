// The rig's supervisor (core/safety/rig_supervisor.hpp) driven step by step with synthetic commands and
// readings: the watchdog trips exactly when the age of the newest valid command passes its threshold and
// never before, the fallback takes over within one sample without a step, control goes back to the shore
// only when its commands are fresh and say synchronized, by a blend, and step() allocates nothing.
#include "core/safety/rig_supervisor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/safety/shore_sync.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::safety {
namespace {

namespace fs = std::filesystem;
constexpr std::uint32_t kSynchronized = 8;  // amb::msg::kCommandSynchronized

experiment::Experiment beam(const std::string& safety = "") {
  const fs::path dir = fs::temp_directory_path() / ("amb_supervisor_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path f = dir / "beam.toml";
  std::ofstream(f) << "name = \"supervisor\"\nrig = \"beam\"\nrig_file = \""
                   << fs::absolute("configs/rigs/beam.toml").string()
                   << "\"\nmode = \"lockstep\"\nduration_s = 10.0\n[controller]\nkind = \"lqg\"\n"
                   << "[link.uplink]\ncable_length_km = 100.0\n[link.downlink]\ncable_length_km = 100.0\n"
                   << safety;
  return experiment::load_experiment(f);
}

struct Driver {
  explicit Driver(const experiment::Experiment& e) : e(e), sup(e) {
    m.sensor_V.size = 1;
    shore.command_V.size = 1;
  }
  /// One step with a shore command of `u` from sample `newest` (fresh when newest = k - loop_steps).
  const ChannelVector& step(std::int64_t k, std::int64_t newest, double u, double y = 0.0, bool sync = true) {
    m.step = k;
    m.sensor_V[0] = y;
    shore.command_V[0] = u;
    shore.from_step = newest;
    shore.flags = sync ? kSynchronized : 0u;
    return sup.step(k, m, shore, newest);
  }
  const experiment::Experiment& e;
  RigSupervisor sup;
  plant::Measurement m;
  link::RigCommand shore;
};

TEST(RigSupervisor, FreshCommandsPassUnchangedAndNeverTrip) {
  const auto e = beam();
  Driver d(e);
  for (std::int64_t k = 0; k < 4000; ++k) {
    const double u = 0.3 * std::sin(0.01 * static_cast<double>(k));
    EXPECT_EQ(d.step(k, k - e.loop_steps, u)[0], u);
    ASSERT_EQ(d.sup.mode(), RigMode::kShore);
  }
  EXPECT_EQ(d.sup.counters().watchdog_trips, 0u);
  EXPECT_EQ(d.sup.counters().fallback_steps, 0u);
}

TEST(RigSupervisor, TripsTheStepTheAgePassesTheThresholdAndNotBefore) {
  const auto e = beam();
  const int threshold = experiment::watchdog_threshold_steps(e);
  EXPECT_EQ(threshold, e.loop_steps + 3);
  Driver d(e);
  std::int64_t k = 0;
  for (; k < 1000; ++k) d.step(k, k - e.loop_steps, 0.1);
  const std::int64_t newest = k - 1 - e.loop_steps;  // then the commands stop
  for (; k - newest <= threshold; ++k) {
    d.step(k, newest, 0.1);
    ASSERT_EQ(d.sup.mode(), RigMode::kShore) << "age " << k - newest;
  }
  const ChannelVector& out = d.step(k, newest, 0.1);
  EXPECT_EQ(d.sup.mode(), RigMode::kFallback);
  EXPECT_EQ(d.sup.age_steps(), threshold + 1);
  EXPECT_EQ(d.sup.counters().watchdog_trips, 1u);
  EXPECT_EQ(out[0], 0.1) << "over the tripping step the held command still acts";
}

TEST(RigSupervisor, AForecastDefersTheTripByItsLength) {
  // The newest command carried F forecast steps ([realtime] forecast_steps): the rig plays them before it
  // holds anything, so the threshold counts from the end of the forecast.
  const auto e = beam();
  const int threshold = experiment::watchdog_threshold_steps(e);
  constexpr int F = 24;
  Driver d(e);
  std::int64_t k = 0;
  for (; k < 1000; ++k) {
    d.shore.apply_step = k;  // each step applies the command designed for it
    d.sup.step(k, d.m, d.shore, k - e.loop_steps, F);
  }
  const std::int64_t newest = k - 1 - e.loop_steps;  // then the commands stop: the last one held
  for (; k - newest <= threshold + F; ++k) {
    d.sup.step(k, d.m, d.shore, newest, F);
    ASSERT_EQ(d.sup.mode(), RigMode::kShore) << "age " << k - newest;
  }
  d.sup.step(k, d.m, d.shore, newest, F);
  EXPECT_EQ(d.sup.mode(), RigMode::kFallback);
  EXPECT_EQ(d.sup.age_steps(), threshold + F + 1);
  EXPECT_EQ(d.sup.counters().watchdog_trips, 1u);
}

TEST(RigSupervisor, CommandsThatKeepComingLateGetNoDeferral) {
  // Ages of L + 10, within threshold + F, but no step applies the command designed for it: after F plus
  // the threshold's margin (3) such steps the forecast no longer defers the trip.
  const auto e = beam();
  constexpr int F = 24;
  Driver d(e);
  std::int64_t k = 0;
  for (; k < 1000; ++k) {
    d.shore.apply_step = k;
    d.sup.step(k, d.m, d.shore, k - e.loop_steps, F);
  }
  const std::int64_t first_late = k;
  for (; k < first_late + 200 && d.sup.mode() == RigMode::kShore; ++k) {
    d.shore.apply_step = k - 10;  // the newest command's step has passed: late, its forecast plays
    d.sup.step(k, d.m, d.shore, k - e.loop_steps - 10, F);
  }
  EXPECT_EQ(d.sup.mode(), RigMode::kFallback);
  EXPECT_EQ(k - first_late, F + 3 + 1) << "the trip comes at the first step past F + 3 off design";
}

TEST(RigSupervisor, TakesOverWithoutAStepInTheCommand) {
  // The shore held the beam with a bias of 0.4 V and a 1X ripple; at the trip the fallback starts from
  // the average and the coils are ramped from the last command to it: no sample-to-sample jump larger
  // than the ripple's own.
  const auto e = beam();
  Driver d(e);
  double last = 0.0, biggest_before = 0.0, biggest_after = 0.0;
  std::int64_t k = 0;
  auto shore_u = [](std::int64_t k) { return 0.4 + 0.05 * std::sin(2.0 * M_PI * 10.0 * k * 5e-4); };
  for (; k < 2000; ++k) {
    const double u = d.step(k, k - e.loop_steps, shore_u(k))[0];
    if (k > 0) biggest_before = std::max(biggest_before, std::abs(u - last));
    last = u;
  }
  const std::int64_t newest = k - 1 - e.loop_steps;
  const double held = shore_u(k - 1);  // the rig holds the last command it applied
  for (int j = 0; j < 200; ++j, ++k) {
    const double u = d.step(k, newest, held)[0];
    biggest_after = std::max(biggest_after, std::abs(u - last));
    last = u;
  }
  ASSERT_EQ(d.sup.mode(), RigMode::kFallback);
  EXPECT_LE(biggest_after, biggest_before) << "the takeover made a step in the coil command";
  EXPECT_NEAR(last, 0.4, 0.02) << "the fallback holds the bias the shore needed (y = 0 throughout)";
}

TEST(RigSupervisor, HandsBackOnlyWhenFreshAndSynchronizedByABlend) {
  const auto e = beam("[safety]\nhandover_s = 0.01\n");  // 20 samples at 2 kHz
  Driver d(e);
  std::int64_t k = 0;
  for (; k < 500; ++k) d.step(k, k - e.loop_steps, 0.2);
  const std::int64_t newest = k - 1 - e.loop_steps;
  for (; k < 800; ++k) d.step(k, newest, 0.2);
  ASSERT_EQ(d.sup.mode(), RigMode::kFallback);
  // Fresh but not synchronized: the fallback stays.
  for (; k < 1300; ++k) {
    d.step(k, k - e.loop_steps, 0.6, 0.0, false);
    ASSERT_EQ(d.sup.mode(), RigMode::kFallback);
  }
  // Synchronized: a blend of 20 samples from the fallback's command to the shore's, then the shore.
  double last = d.step(k, k - e.loop_steps, 0.6)[0];
  ++k;
  EXPECT_EQ(d.sup.mode(), RigMode::kHandover);
  int blend = 0;
  while (d.sup.mode() == RigMode::kHandover) {
    const double u = d.step(k, k - e.loop_steps, 0.6)[0];
    ++blend;
    EXPECT_LE(std::abs(u - last), 0.6 / 10.0) << "blend step " << blend;
    last = u;
    ++k;
  }
  EXPECT_EQ(blend, 20);
  EXPECT_EQ(d.sup.mode(), RigMode::kShore);
  EXPECT_EQ(last, 0.6);
  EXPECT_EQ(d.sup.counters().handovers, 1u);
  EXPECT_EQ(d.sup.counters().watchdog_trips, 1u);
}

TEST(RigSupervisor, WithoutTheFallbackTheHeldCommandActsAndTripsAreCounted) {
  const auto e = beam("[safety]\nfallback = false\n");
  Driver d(e);
  std::int64_t k = 0;
  for (; k < 100; ++k) d.step(k, k - e.loop_steps, 0.2);
  for (; k < 400; ++k) EXPECT_EQ(d.step(k, 90, 0.2)[0], 0.2);
  EXPECT_EQ(d.sup.mode(), RigMode::kShore);
  EXPECT_EQ(d.sup.counters().watchdog_trips, 1u);
}

TEST(RigSupervisor, StepAllocatesNothing) {
  const auto e = beam();
  Driver d(e);
  test::AllocationCounter count;
  for (std::int64_t k = 0; k < 3000; ++k) d.step(k, k < 1000 || k > 2000 ? k - e.loop_steps : 990, 0.1, 0.01);
  EXPECT_EQ(count.count(), 0u);
  EXPECT_GE(d.sup.counters().handovers, 1u) << "every mode was visited";
}

TEST(CommandIsValid, OnlyFiniteInRange) {
  ChannelVector v;
  v.size = 2;
  v[0] = 1.0;
  v[1] = -2.0;
  EXPECT_TRUE(command_is_valid(v, 2.0));
  v[1] = -2.0000001;
  EXPECT_FALSE(command_is_valid(v, 2.0));
  v[1] = std::nan("");
  EXPECT_FALSE(command_is_valid(v, 2.0));
  v[1] = INFINITY;
  EXPECT_FALSE(command_is_valid(v, 2.0));
}

TEST(ShoreSync, SynchronizedAfterSyncTimeOfFreshSamplesAndAgainAfterAGap) {
  const auto e = beam("[safety]\nsync_s = 0.005\n");  // 10 samples
  ShoreSync s(e);
  std::int64_t k = 0;
  for (; k < 10; ++k) EXPECT_FALSE(s.on_sample(k));
  EXPECT_TRUE(s.on_sample(k++));
  // Losing a sample here and there is no gap the watchdog sees.
  k += 2;
  EXPECT_TRUE(s.on_sample(k++));
  // An outage longer than the watchdog's threshold: track again.
  k += experiment::watchdog_threshold_steps(e) + 1;
  for (int j = 0; j < 10; ++j) EXPECT_FALSE(s.on_sample(k++));
  EXPECT_TRUE(s.on_sample(k));
}

}  // namespace
}  // namespace amb::safety

namespace amb::safety {
namespace {

TEST(ShoreSync, BlindAnswersKeepTheControllerClockAndAllocateNothing) {
  // A PID stands in for the shore's controller: the lost samples are answered with no value (its held
  // input), only gaps within the watchdog's threshold, and without an allocation.
  const auto e = beam("[safety]\nsync_s = 0.005\n");
  control::PidGains g;
  control::PidControllerOptions o;
  o.channels = 1;
  o.sample_time_s = e.sample_time_s;
  control::PidController pid(g, o);
  pid.configure();
  pid.activate();
  ShoreSync s(e);
  control::ControllerInput in, blind;
  control::ControllerOutput out;
  in.sensor_V.size = 1;
  std::int64_t answered_blind = 0;
  test::AllocationCounter count;
  for (std::int64_t k = 0; k < 2000; k += (k % 7 == 3 ? 3 : 1)) {  // two samples lost in every seven
    const std::int64_t lost = s.blind_steps(k);
    answered_blind += lost;
    if (lost > 0) answer_blind(pid, k, lost, blind, out);
    in.step = k;
    in.sensor_V[0] = 0.01;
    pid.update(in, out);
    s.on_sample(k);
  }
  EXPECT_EQ(count.count(), 0u);
  EXPECT_GT(answered_blind, 400);
  EXPECT_EQ(s.blind_steps(2000 + experiment::watchdog_threshold_steps(e) + 5), 0)
      << "a gap the watchdog sees is not answered blind";
}

}  // namespace
}  // namespace amb::safety
