// The shore's per-sample body (shore_controller/shore_loop.hpp) allocates nothing, driven in-process with
// its real DDS endpoints on the default profiles against a link played by another process that sends
// sensor samples and takes the commands: the beam's plain loop, and the rotor's with a forecast in every
// command.
#include "shore_controller/shore_loop.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "core/dds/app.hpp"
#include "core/dds/log_path.hpp"
#include "core/design/controller_factory.hpp"
#include "tests/loops/loop_peer.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::shore {
namespace {

using namespace std::chrono_literals;

// The link's side in the shore domain: a sample every 500 us, commands taken. rotor_rpm = 0: the beam
// hanging still (one channel); else four channels of a 1X orbit at that speed, with its speed and angle.
void play_link(const experiment::Experiment& e, double rotor_rpm = 0.0) {
  dds::Participant p(dds::participant_options(e, e.dds.shore_domain, "link-peer", ""));
  const std::string profile = dds::control_profile(e.mode);
  dds::Writer<amb::msg::SensorSamplePubSubType> sensor(p, dds::kSensorTopic, profile);
  dds::Reader<amb::msg::ActuatorCommandPubSubType> command(p, dds::kCommandTopic, profile);
  amb::msg::SensorSample s;
  amb::msg::ActuatorCommand c;
  s.rig_id(e.rig_id);
  s.channel_count(rotor_rpm > 0.0 ? 4 : 1);
  const double w = rotor_rpm * 2.0 * M_PI / 60.0;
  for (std::uint64_t k = 0;; ++k) {
    const double th = w * e.sample_time_s * static_cast<double>(k);
    s.step(k);
    s.stamp_ns(dds::monotonic_ns());
    if (rotor_rpm > 0.0) {
      s.speed_rad_s(w);
      s.rotor_angle_rad(std::fmod(th, 2.0 * M_PI));
      for (int i = 0; i < 4; ++i) s.sensor_V()[static_cast<std::size_t>(i)] = 1e-3 * std::cos(th + 0.5 * i);
    } else {
      s.sensor_V()[0] = 1e-3 * std::sin(1e-2 * static_cast<double>(k));
    }
    sensor.write(s);
    while (command.take(c)) {
    }
    std::this_thread::sleep_for(500us);
  }
}

// The shore under test: its controller, endpoints and loop, matched with the peer and active.
struct ShoreUnderTest {
  explicit ShoreUnderTest(const experiment::Experiment& e)
      : controller(control::make_controller(e)),
        dp(dds::participant_options(e, e.dds.shore_domain, "shore-under-test", "")),
        sensor(dp, dds::kSensorTopic, dds::control_profile(e.mode)),
        command(dp, dds::kCommandTopic, e.mode),
        log(dp, dds::kShoreLogTopic, e.rig_id, e.mode),
        loop(e, *controller, sensor, command, log.batcher()) {}
  std::unique_ptr<control::Controller> controller;
  dds::Participant dp;
  dds::Reader<amb::msg::SensorSamplePubSubType> sensor;
  dds::ControlWriter<amb::msg::ActuatorCommandPubSubType> command;
  dds::LogPath<amb::msg::ShoreLogBatchPubSubType> log;
  ShoreLoop loop;
};

TEST(ShoreLoop, ServingSamplesAllocatesNothing) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  const experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/beam_levitation.toml", "realtime", 44);
  const Subprocess link = test::start_peer([&] { play_link(e); });
  ShoreUnderTest shore(e);
  auto& [controller, dp, sensor, command, log, loop] = shore;
  ASSERT_TRUE(sensor.wait_matched(1, 20s));
  ASSERT_TRUE(command.wait_matched(1, 20s));
  controller->activate();
  auto serve = [&](std::uint64_t samples, std::size_t& allocations) {
    const std::uint64_t until = loop.counters().updates + samples;
    const auto give_up = std::chrono::steady_clock::now() + 60s;
    while (loop.counters().updates < until) {
      ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "the peer's samples stopped coming";
      test::AllocationCounter counter;
      sensor.wait(20ms);
      loop.serve();
      allocations += counter.count();
    }
  };
  std::size_t warmup = 0, allocations = 0;
  serve(200, warmup);
  serve(2000, allocations);
  std::printf("shore loop: %zu allocations in %llu updates (%zu while warming up)\n", allocations,
              static_cast<unsigned long long>(loop.counters().updates), warmup);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(loop.counters().failed_command_writes, 0u);
  EXPECT_GT(log.batcher().records(1), 2000u);  // the commands it sent were logged
  EXPECT_GT(loop.median_update_s(), 0.0);
}

TEST(ShoreLoop, ForecastingAllocatesNothingAndTheCommandsCarryIt) {
  if (!test::first_peer_in_process())
    GTEST_SKIP() << "forks a peer: one such test per process (ctest runs each alone)";
  // demo_realtime: the TPF, a periodic forecast of 32 steps, the model's below its speed.
  const experiment::Experiment e =
      test::loop_test_experiment("configs/experiments/demo_realtime.toml", "realtime", 54);
  ASSERT_EQ(e.forecast_steps, 32);
  ASSERT_EQ(e.forecast, "periodic");
  const Subprocess link = test::start_peer([&] { play_link(e, 4000.0); });  // 90 samples a revolution
  ShoreUnderTest shore(e);
  auto& [controller, dp, sensor, command, log, loop] = shore;
  ASSERT_TRUE(sensor.wait_matched(1, 20s));
  ASSERT_TRUE(command.wait_matched(1, 20s));
  controller->activate();
  std::size_t allocations = 0;
  const auto give_up = std::chrono::steady_clock::now() + 60s;
  while (loop.counters().updates < 200) {  // warm-up, more than a revolution of history
    ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "the peer's samples stopped coming";
    sensor.wait(20ms);
    loop.serve();
  }
  const ShoreCounters before = loop.counters();
  while (loop.counters().updates < before.updates + 2000) {
    ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "the peer's samples stopped coming";
    test::AllocationCounter counter;
    sensor.wait(20ms);
    loop.serve();
    allocations += counter.count();
  }
  const ShoreCounters& c = loop.counters();
  const std::uint64_t updates = c.updates - before.updates;
  const std::uint64_t forecast = c.forecast_commands - before.forecast_commands;
  const std::uint64_t periodic = c.periodic_forecasts - before.periodic_forecasts;
  std::printf("shore loop with forecasts: %zu allocations in %llu updates; %llu forecasts, %llu periodic\n",
              allocations, static_cast<unsigned long long>(updates), static_cast<unsigned long long>(forecast),
              static_cast<unsigned long long>(periodic));
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(forecast, updates) << "every command carries a forecast";
  EXPECT_GE(periodic + updates / 100, updates) << "at 4000 rpm, the revolution before (a lost sample aside)";
}

}  // namespace
}  // namespace amb::shore
