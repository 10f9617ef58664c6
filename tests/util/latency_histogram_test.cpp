#include "core/util/latency_histogram.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tests/support/alloc_counter.hpp"

namespace amb {
namespace {

TEST(LatencyHistogram, BinsCoverEveryValueInOrder) {
  // Every value falls into the bin whose edges hold it, and bins are contiguous.
  for (std::uint64_t v :
       {0ull, 1ull, 31ull, 63ull, 64ull, 65ull, 1000ull, 83333ull, 1234567ull, 500000000ull}) {
    const std::size_t i = LatencyHistogram::index(v);
    ASSERT_LT(i, LatencyHistogram::kBins);
    EXPECT_LE(LatencyHistogram::lower_ns(i), v) << v;
    if (i + 1 < LatencyHistogram::kBins) {
      EXPECT_GT(LatencyHistogram::lower_ns(i + 1), v) << v;
    }
  }
  for (std::size_t i = 1; i < LatencyHistogram::kBins; ++i)
    ASSERT_GT(LatencyHistogram::lower_ns(i), LatencyHistogram::lower_ns(i - 1)) << i;
}

TEST(LatencyHistogram, QuantilesWithinOneBinOfTheExactOnes) {
  std::mt19937_64 rng(7);
  std::lognormal_distribution<double> d(std::log(20000.0), 1.0);  // about 20 us, long tail
  std::vector<std::int64_t> v(100000);
  LatencyHistogram h;
  for (auto& x : v) {
    x = static_cast<std::int64_t>(d(rng));
    h.record(x);
  }
  std::sort(v.begin(), v.end());
  for (double q : {0.5, 0.9, 0.99, 0.999}) {
    const auto exact = v[static_cast<std::size_t>(std::ceil(q * v.size())) - 1];
    const auto est = h.quantile_ns(q);
    EXPECT_GE(est, exact) << q;
    EXPECT_LE(static_cast<double>(est), 1.0 + exact * (1.0 + 1.0 / 32)) << q;
  }
  EXPECT_EQ(h.max_ns(), v.back());
  EXPECT_EQ(h.quantile_ns(1.0), v.back());
  EXPECT_EQ(h.count(), v.size());
}

TEST(LatencyHistogram, NegativeAndHugeValues) {
  LatencyHistogram h;
  EXPECT_EQ(h.quantile_ns(0.5), 0);
  h.record(-5);
  h.record(4'000'000'000LL);  // 4 s: the last bin, the maximum exact
  EXPECT_EQ(h.quantile_ns(0.5), 0);
  EXPECT_EQ(h.quantile_ns(0.99), 4'000'000'000LL);
  EXPECT_EQ(h.max_ns(), 4'000'000'000LL);
}

TEST(LoopTiming, SummaryInSecondsAndRecordingAllocatesNothing) {
  LoopTimingHistograms t;
  test::AllocationCounter counter;
  for (int i = 0; i < 1000; ++i) {
    t.wake.record(1000 * (i % 10));
    t.cost.record(50000);
    ++t.iterations;
  }
  EXPECT_EQ(counter.count(), 0u);
  const LoopTimingSummary s = summarize(t);
  EXPECT_EQ(s.iterations, 1000u);
  EXPECT_NEAR(s.wake_max_s, 9e-6, 1e-12);
  EXPECT_NEAR(s.wake_p50_s, 4e-6, 4e-6 / 32 + 1e-9);
  EXPECT_NEAR(s.cost_p99_s, 50e-6, 50e-6 / 32 + 1e-9);
}

}  // namespace
}  // namespace amb
