// The PM QoS idle latency request: held while the object lives, gone when it dies, nothing asked for -1.
#include "core/util/cpu_idle_latency.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

#include "core/util/host_probe.hpp"

namespace amb {
namespace {

bool device_writable() { return access("/dev/cpu_dma_latency", W_OK) == 0; }

TEST(CpuIdleLatency, HoldsTheKernelsLimitWhileAliveAndReleasesItAfter) {
  if (!device_writable()) GTEST_SKIP() << "/dev/cpu_dma_latency not writable here (needs root)";
  const long before = current_cpu_idle_latency_us();
  ASSERT_GT(before, 0) << "another process already holds a request of 0; the test cannot tell ours apart";
  {
    const CpuIdleLatencyRequest hold(0);
    ASSERT_TRUE(hold.active()) << hold.describe();
    EXPECT_EQ(current_cpu_idle_latency_us(), 0);
    EXPECT_NE(hold.describe().find("polling"), std::string::npos) << hold.describe();
  }
  EXPECT_EQ(current_cpu_idle_latency_us(), before);
}

TEST(CpuIdleLatency, ANegativeLatencyAsksForNothing) {
  const long before = current_cpu_idle_latency_us();
  const CpuIdleLatencyRequest none(-1);
  EXPECT_FALSE(none.active());
  EXPECT_EQ(none.describe(), "no idle latency request");
  EXPECT_EQ(current_cpu_idle_latency_us(), before);
}

TEST(CpuIdleLatency, TheHostProbeHoldsItsRequestDuringTheProbe) {
  if (!device_writable()) GTEST_SKIP() << "/dev/cpu_dma_latency not writable here (needs root)";
  const long before = current_cpu_idle_latency_us();
  ASSERT_GT(before, 0);
  HostProbeOptions o;
  o.seconds = 0.2;
  o.rate_hz = 1000.0;
  o.cpus = {0};
  o.idle_latency_us = 0;
  const HostProbe p = probe_host(o);
  EXPECT_EQ(p.idle_latency_limit_us, 0);
  EXPECT_NE(p.idle.find("polling"), std::string::npos) << p.idle;
  EXPECT_EQ(current_cpu_idle_latency_us(), before);
  o.idle_latency_us = -1;
  EXPECT_EQ(probe_host(o).idle_latency_limit_us, before);
}

}  // namespace
}  // namespace amb
