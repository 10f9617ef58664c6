// WakePacer, driven by synthetic wakeup latencies: the lead is the configured quantile of the recent
// latencies plus the margin, clamped, capped by the spin budget at high release rates, follows a host that
// becomes quieter, and a simulated loop that blocks until the lead is late about as often as the quantile
// allows. No allocation on the real-time calls.
#include "core/link/wake_pacer.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "tests/support/alloc_counter.hpp"

namespace amb::link {
namespace {

WakePacer::Options wide() {
  WakePacer::Options o;
  o.max_lead_ns = 1000000;
  return o;
}

TEST(WakePacer, StartsAtTheInitialLeadAndSpinsOnlyWithinIt) {
  WakePacer p;
  EXPECT_EQ(p.lead_ns(), WakePacer::Options{}.initial_lead_ns);
  EXPECT_TRUE(p.should_spin(0, p.lead_ns()));
  EXPECT_FALSE(p.should_spin(0, p.lead_ns() + 1));
  EXPECT_EQ(p.block_until_ns(1000000), 1000000 - p.lead_ns());
}

TEST(WakePacer, LeadIsTheQuantilePlusMargin) {
  WakePacer p(wide());
  // Latencies 1, 2, ..., 128 us over and over; the update after the 248th sees each of them once in its
  // window, and the 0.9 quantile of 128 values is the 116th smallest (ceil(115.2)).
  for (int k = 0; k < 248; ++k) p.on_timed_wake(0, (k % 128 + 1) * 1000);
  EXPECT_EQ(p.latency_quantile_ns(), 116000);
  EXPECT_EQ(p.lead_ns(), 116000 + WakePacer::Options{}.margin_ns);
}

TEST(WakePacer, LeadIsClampedAndEarlyReturnsCountAsZero) {
  WakePacer::Options o;
  o.min_lead_ns = 5000;
  o.max_lead_ns = 50000;
  WakePacer p(o);
  for (int k = 0; k < 64; ++k) p.on_timed_wake(1000000, 1000000 + 400000);  // 400 us late: capped
  EXPECT_EQ(p.lead_ns(), 50000);
  for (int k = 0; k < 128; ++k) p.on_timed_wake(1000000, 999000);  // 1 us early: latency 0
  EXPECT_EQ(p.latency_quantile_ns(), 0);
  EXPECT_EQ(p.lead_ns(), 5000);  // 0 + margin 2 us, raised to the minimum
}

TEST(WakePacer, FollowsAHostThatBecomesQuieter) {
  WakePacer p(wide());
  for (int k = 0; k < 128; ++k) p.on_timed_wake(0, 80000);
  EXPECT_EQ(p.lead_ns(), 82000);
  for (int k = 0; k < 128; ++k) p.on_timed_wake(0, 6000);  // the window has forgotten the 80 us
  EXPECT_EQ(p.lead_ns(), 8000);
}

TEST(WakePacer, SpinBudgetCapsTheLeadAtHighReleaseRates) {
  WakePacer p(wide());
  for (int k = 0; k < 128; ++k) p.on_timed_wake(0, 60000);
  EXPECT_EQ(p.lead_ns(), 62000);
  // 24000 releases per second (12 kHz each way): 41667 ns apart; 15 % of that is 6250 ns.
  std::int64_t t = 0;
  for (int k = 0; k < 400; ++k) {
    p.on_release(t);
    t += 41667;
  }
  EXPECT_NEAR(static_cast<double>(p.mean_gap_ns()), 41667.0, 2.0);
  EXPECT_NEAR(static_cast<double>(p.lead_ns()), 0.15 * 41667.0, 2.0);
  // At 2000 releases per second the quantile wins again (15 % of 500 us = 75 us > 62 us).
  for (int k = 0; k < 400; ++k) {
    p.on_release(t);
    t += 500000;
  }
  EXPECT_EQ(p.lead_ns(), 62000);
}

// A loop that blocks until the lead before each deadline, on a host whose wakeup latency is 20 us plus an
// exponential tail of mean 10 us (seeded). After the first window the share of releases that the wakeup
// makes late is close to 1 - quantile: the exponential's 0.9 quantile is 20 + 10 ln 10 = 43.0 us.
TEST(WakePacer, SimulatedLoopIsLateAboutAsOftenAsTheQuantileAllows) {
  WakePacer p(wide());
  std::mt19937_64 gen(42);
  std::exponential_distribution<double> tail(1.0 / 10000.0);
  std::int64_t deadline = 1000000;
  int late = 0, counted = 0;
  for (int k = 0; k < 20000; ++k) {
    const std::int64_t wake = p.block_until_ns(deadline);
    const std::int64_t woke = wake + 20000 + static_cast<std::int64_t>(tail(gen));
    p.on_timed_wake(wake, woke);
    if (k >= 256) {
      ++counted;
      if (woke > deadline) ++late;
    }
    p.on_release(deadline);
    deadline += 500000;
  }
  const double late_share = static_cast<double>(late) / counted;
  EXPECT_GT(late_share, 0.04);
  EXPECT_LT(late_share, 0.12);
  EXPECT_NEAR(static_cast<double>(p.latency_quantile_ns()), 43026.0, 4000.0);
}

TEST(WakePacer, RealTimeCallsDoNotAllocate) {
  WakePacer p;
  test::AllocationCounter counter;
  std::int64_t t = 0;
  bool spin = false;
  for (int k = 0; k < 1000; ++k) {
    spin ^= p.should_spin(t, t + 10000);
    p.on_timed_wake(p.block_until_ns(t), t + 3000 + (k % 7) * 1000);
    p.on_release(t);
    t += 83333;
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(p.latency_count(), 0u);
}

TEST(WakePacer, RejectsBadOptions) {
  auto with = [](auto change) {
    WakePacer::Options o;
    change(o);
    return o;
  };
  EXPECT_THROW(WakePacer(with([](auto& o) { o.quantile = 0.0; })), std::invalid_argument);
  EXPECT_THROW(WakePacer(with([](auto& o) { o.quantile = 1.5; })), std::invalid_argument);
  EXPECT_THROW(WakePacer(with([](auto& o) { o.spin_budget = 0.0; })), std::invalid_argument);
  EXPECT_THROW(WakePacer(with([](auto& o) { o.margin_ns = -1; })), std::invalid_argument);
  EXPECT_THROW(WakePacer(with([](auto& o) { o.max_lead_ns = o.min_lead_ns - 1; })), std::invalid_argument);
}

}  // namespace
}  // namespace amb::link
