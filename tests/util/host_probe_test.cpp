// The host probe: one periodic thread per CPU asked for, each wake-up counted, bad options refused by name.
#include "core/util/host_probe.hpp"

#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <string>

namespace amb {
namespace {

TEST(HostProbe, CountsEveryWakeUpOfEachCpuAskedFor) {
  HostProbeOptions o;
  o.seconds = 0.3;
  o.rate_hz = 1000.0;
  o.cpus = {0};
  const HostProbe p = probe_host(o);
  ASSERT_EQ(p.cpus.size(), 1u);
  const HostProbeCpu& c = p.cpus[0];
  EXPECT_EQ(c.cpu, 0);
  // 300 deadlines; a wake-up more than a period late skips the ones it overslept.
  EXPECT_LE(c.wake.count(), 300u);
  EXPECT_GE(c.wake.count() + 10 * c.behind_schedule, 290u);
  EXPECT_GT(c.wake.quantile_ns(0.5), 0);
  EXPECT_LE(c.over_10ms, c.over_3ms);
  EXPECT_LE(c.over_3ms, c.over_1ms);
  EXPECT_GE(p.needed_jitter_budget_steps(), 1);
  EXPECT_FALSE(p.preemption.empty());
  EXPECT_FALSE(p.preemption_source.empty());
  EXPECT_GE(p.steal_s, 0.0);
}

TEST(InterruptionProbe, SeesTheCpuTakenByAnotherThread) {
  // A second busy thread on the same CPU: the scheduler shares the CPU between the two, so the probe's
  // thread loses about half of the time, in slices of milliseconds.
  std::atomic<bool> stop{false};
  std::thread rival([&stop] {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(0, &set);
    pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    while (!stop.load(std::memory_order_relaxed)) {
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const InterruptionProbe shared = probe_interruptions(0.5, {0});
  stop = true;
  rival.join();
  ASSERT_EQ(shared.cpus.size(), 1u);
  const InterruptionProbeCpu& c = shared.cpus[0];
  EXPECT_EQ(c.cpu, 0);
  EXPECT_GT(static_cast<double>(c.lost_ns), 0.2 * 0.5e9) << "the rival's share was not seen";
  EXPECT_LE(static_cast<double>(c.lost_ns), 0.5e9 * 1.05);
  EXPECT_GE(c.over_100us, 3u);
  EXPECT_GT(c.recurrence_ns, 100'000);
  EXPECT_GE(c.gaps.max_ns(), 100'000);
  EXPECT_LE(c.over_100us, c.gaps.count());

  try {
    probe_interruptions(0.0, {0});
    FAIL() << "0 s accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("interruption seconds = 0"), std::string::npos) << e.what();
  }
  try {
    probe_interruptions(0.1, {0}, 10);
    FAIL() << "a 10 ns threshold accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("interruption threshold = 10 ns"), std::string::npos) << e.what();
  }
}

TEST(HostProbe, RefusesOptionsOutOfRangeByName) {
  HostProbeOptions o;
  o.rate_hz = 0.0;
  try {
    probe_host(o);
    FAIL() << "rate 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rate_hz = 0"), std::string::npos) << e.what();
  }
  o = HostProbeOptions{};
  o.seconds = 1e9;
  EXPECT_THROW(probe_host(o), std::invalid_argument);
  o = HostProbeOptions{};
  o.priority = 99;
  EXPECT_THROW(probe_host(o), std::invalid_argument);
}

TEST(HostProbe, TheBudgetCoversTheWorstP999InWholeSamplesPlusOne) {
  HostProbe p;
  p.options.rate_hz = 1000.0;  // 1 ms per sample
  p.cpus.resize(2);
  for (int i = 0; i < 1000; ++i) p.cpus[0].wake.record(10'000);
  for (int i = 0; i < 1000; ++i) p.cpus[1].wake.record(i < 990 ? 10'000 : 2'500'000);  // 1 % at 2.5 ms
  p.cpus[1].behind_schedule = 10;
  EXPECT_EQ(p.needed_jitter_budget_steps(), 3 + 1);  // p99.9 of cpu 1 within a bin of 2.5 ms: 3 samples
  EXPECT_DOUBLE_EQ(p.worst_behind_fraction(), 0.01);
}

}  // namespace
}  // namespace amb
