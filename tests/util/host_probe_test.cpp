// The host probe: one periodic thread per CPU asked for, each wake-up counted, bad options refused by name.
#include "core/util/host_probe.hpp"
#include "tools/host_check.hpp"

#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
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

// A sysfs tree as the kernel lays it out: the admin interface's kdamonds and the DAMON modules.
class DamonTree : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::temp_directory_path() /
            ("amb_damon_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(root_);
  }
  void TearDown() override { std::filesystem::remove_all(root_); }
  void put(const std::string& rel, const std::string& text) {
    const std::filesystem::path p = root_ / rel;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p) << text << "\n";
  }
  std::string kdamonds() const { return (root_ / "kdamonds").string(); }
  std::string modules() const { return (root_ / "module").string(); }
  std::filesystem::path root_;
};

TEST_F(DamonTree, ReadsTheMonitorsThatAreOnAndHowToStopThem) {
  put("kdamonds/nr_kdamonds", "2");
  put("kdamonds/0/state", "on");
  put("kdamonds/0/pid", "351");
  put("kdamonds/0/contexts/nr_contexts", "1");
  put("kdamonds/0/contexts/0/operations", "paddr");
  put("kdamonds/0/contexts/0/monitoring_attrs/intervals/aggr_us", "5000000");
  put("kdamonds/0/contexts/0/schemes/nr_schemes", "2");
  put("kdamonds/0/contexts/0/schemes/0/action", "pageout");
  put("kdamonds/0/contexts/0/schemes/1/action", "stat");
  put("kdamonds/1/state", "off");
  put("kdamonds/1/pid", "-1");
  put("module/damon_reclaim/parameters/enabled", "Y");
  put("module/damon_reclaim/parameters/kdamond_pid", "77");
  put("module/damon_reclaim/parameters/aggr_interval", "100000");
  put("module/damon_lru_sort/parameters/enabled", "N");

  const std::vector<KernelMemoryMonitor> m = read_damon_monitors(kdamonds(), modules());
  ASSERT_EQ(m.size(), 2u) << "kdamond 1 is off and damon_lru_sort is not enabled";
  EXPECT_EQ(m[0].name, "kdamond 0");
  EXPECT_EQ(m[0].pid, 351);
  EXPECT_EQ(m[0].operations, "paddr");
  EXPECT_DOUBLE_EQ(m[0].aggregation_s, 5.0);
  EXPECT_EQ(m[0].actions, (std::vector<std::string>{"pageout", "stat"}));
  EXPECT_EQ(m[0].stop_path, kdamonds() + "/0/state");
  EXPECT_EQ(m[0].stop_value, "off");
  EXPECT_EQ(m[0].start_value, "on");
  EXPECT_EQ(m[1].name, "damon_reclaim");
  EXPECT_EQ(m[1].pid, 77);
  EXPECT_DOUBLE_EQ(m[1].aggregation_s, 0.1);
  EXPECT_EQ(m[1].actions, (std::vector<std::string>{"pageout"}));
  EXPECT_EQ(m[1].stop_path, modules() + "/damon_reclaim/parameters/enabled");
  EXPECT_EQ(m[1].stop_value, "N");

  // What amb-hostcheck and a run's host check say of it, and write into host_check.json.
  HostProbe p;
  p.options.rate_hz = 6000.0;
  p.damon = m;
  const std::string text = tools::describe_host_probe(p);
  EXPECT_NE(text.find("DAMON is on (kdamond 0, kernel thread 351, paddr, schemes: pageout, stat, aggregation every "
                      "5 s)"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("echo off > " + kdamonds() + "/0/state"), std::string::npos) << text;
  EXPECT_NE(text.find("echo N > " + modules() + "/damon_reclaim/parameters/enabled"), std::string::npos) << text;
  // amb-run logs the monitors apart (as warnings): the rest of the text without them, they alone.
  EXPECT_EQ(tools::describe_host_probe(p, false).find("DAMON"), std::string::npos);
  EXPECT_EQ(tools::describe_host_probe(p, false) + tools::describe_damon(p), text);
  const nlohmann::json j = tools::host_probe_json(p);
  ASSERT_EQ(j.at("damon").size(), 2u);
  EXPECT_EQ(j.at("damon")[0].at("pid"), 351);
  EXPECT_EQ(j.at("damon")[0].at("stop"), "echo off > " + kdamonds() + "/0/state");
  EXPECT_EQ(j.at("damon")[1].at("actions")[0], "pageout");
}

TEST_F(DamonTree, WhatIsNotANumberIsNotReadAsOne) {
  put("kdamonds/0/state", "on");
  put("kdamonds/0/pid", "35x");
  put("kdamonds/0/contexts/0/monitoring_attrs/intervals/aggr_us", "--");
  put("module/damon_reclaim/parameters/enabled", "Y");
  put("module/damon_reclaim/parameters/kdamond_pid", "-1");
  put("module/damon_reclaim/parameters/aggr_interval", "99999999999999999999999");
  const std::vector<KernelMemoryMonitor> m = read_damon_monitors(kdamonds(), modules());
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].pid, -1);
  EXPECT_EQ(m[0].aggregation_s, 0.0);
  EXPECT_TRUE(m[0].actions.empty()) << "no schemes directory";
  EXPECT_EQ(m[1].pid, -1);
  EXPECT_EQ(m[1].aggregation_s, 0.0) << "out of range";
  HostProbe p;
  p.options.rate_hz = 6000.0;
  p.damon = m;
  const std::string text = tools::describe_host_probe(p);
  EXPECT_NE(text.find("DAMON is on (kdamond 0, no scheme):"), std::string::npos) << text;
}

TEST_F(DamonTree, NoDamonIsNoMonitor) {
  EXPECT_TRUE(read_damon_monitors(kdamonds(), modules()).empty()) << "directories that do not exist";
  put("kdamonds/0/state", "off");
  put("module/damon_reclaim/parameters/enabled", "N");
  EXPECT_TRUE(read_damon_monitors(kdamonds(), modules()).empty());
  HostProbe p;
  p.options.rate_hz = 6000.0;
  EXPECT_EQ(tools::describe_host_probe(p).find("DAMON"), std::string::npos);
  EXPECT_TRUE(tools::host_probe_json(p).at("damon").empty());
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
