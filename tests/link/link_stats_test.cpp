// Streaming delay statistics: bucket layout, quantiles against an exact sort, windows, no allocation.
#include "core/link/link_stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tests/support/alloc_counter.hpp"

namespace amb::link {
namespace {

// The layout and quantiles are amb::BasicLatencyHistogram's (tests/util/latency_histogram_test.cpp); these
// check what the link's statistics need of its 7-bit instance.
TEST(DelayHistogram, BucketsTileTheRangeWithBoundedWidth) {
  std::uint64_t expected_low = 0;
  for (std::size_t b = 0; b + 1 < DelayHistogram::kBins; ++b) {
    const std::uint64_t lo = DelayHistogram::lower_ns(b);
    const std::uint64_t hi = DelayHistogram::lower_ns(b + 1);
    ASSERT_EQ(lo, expected_low) << b;  // contiguous, no gaps or overlaps
    ASSERT_GT(hi, lo);
    ASSERT_LE(static_cast<double>(hi - lo), std::max(1.0, static_cast<double>(lo) / 128.0)) << b;
    ASSERT_EQ(DelayHistogram::index(lo), b);
    ASSERT_EQ(DelayHistogram::index(hi - 1), b);
    expected_low = hi;
  }
  // The last bucket is 2^30 ns wide and ends at 2^38 ns (275 s).
  EXPECT_EQ(DelayHistogram::lower_ns(DelayHistogram::kBins - 1) + (std::uint64_t{1} << 30),
            std::uint64_t{1} << 38);
  EXPECT_EQ(DelayHistogram::index((std::uint64_t{1} << 38) - 1), DelayHistogram::kBins - 1);
  EXPECT_EQ(DelayHistogram::index(std::uint64_t{1} << 50), DelayHistogram::kBins - 1);
}

TEST(DelayHistogram, QuantilesMatchAnExactSortWithinOneBucketAbove) {
  std::mt19937_64 rng(3);
  std::lognormal_distribution<double> dist(std::log(300e3), 0.5);  // around 300 us
  DelayHistogram h;
  std::vector<std::int64_t> values;
  for (int i = 0; i < 100000; ++i) {
    const auto v = static_cast<std::int64_t>(dist(rng));
    values.push_back(v);
    h.record(v);
  }
  std::sort(values.begin(), values.end());
  for (double q : {0.01, 0.5, 0.9, 0.99, 0.999}) {
    // Nearest rank: the ceil(q n)-th smallest value.
    const std::int64_t exact = values[static_cast<std::size_t>(std::ceil(q * values.size())) - 1];
    EXPECT_GE(h.quantile_ns(q), exact) << q;
    EXPECT_LE(static_cast<double>(h.quantile_ns(q)), exact * (1.0 + 1.0 / 128.0) + 1) << q;
  }
  EXPECT_EQ(h.max_ns(), values.back());
  EXPECT_EQ(h.min_ns(), values.front());
  EXPECT_EQ(h.quantile_ns(1.0), values.back());
  EXPECT_EQ(h.count(), 100000u);
}

TEST(DelayHistogram, SmallValuesAreExactAndEmptyIsZero) {
  DelayHistogram h;
  EXPECT_EQ(h.quantile_ns(0.5), 0);
  for (std::int64_t v : {5, 1, 3, 2, 4}) h.record(v);
  EXPECT_EQ(h.quantile_ns(0.5), 3);
  EXPECT_EQ(h.quantile_ns(0.2), 1);
  EXPECT_EQ(h.quantile_ns(0.21), 2);
  EXPECT_DOUBLE_EQ(h.mean_ns(), 3.0);
  h.record(-5);  // counts as 0
  EXPECT_EQ(h.min_ns(), 0);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.max_ns(), 0);
  EXPECT_EQ(h.min_ns(), 0);
}

TEST(DirectionStats, WindowResetsRunDoesNot) {
  DirectionStats s;
  for (int i = 0; i < 10; ++i) {
    s.on_received();
    s.on_forwarded(100000);
  }
  StatsSnapshot a = s.snapshot(true);
  EXPECT_EQ(a.window_count, 10u);
  EXPECT_DOUBLE_EQ(a.window_p50_s, 100e-6);
  s.on_received();
  s.on_forwarded(200000);
  s.on_received();
  s.on_dropped_loss();
  StatsSnapshot b = s.snapshot(true);
  EXPECT_EQ(b.window_count, 1u);
  EXPECT_DOUBLE_EQ(b.window_max_s, 200e-6);
  EXPECT_DOUBLE_EQ(b.run_max_s, 200e-6);
  EXPECT_GE(b.run_p50_s, 100e-6);  // a bucket's upper edge: above by less than 0.8 %
  EXPECT_LE(b.run_p50_s, 100e-6 * (1.0 + 1.0 / 128));
  EXPECT_EQ(b.run_count, 11u);
  EXPECT_EQ(b.received, 12u);
  EXPECT_EQ(b.dropped, 1u);
}

TEST(DirectionStats, RecordAndSnapshotDoNotAllocate) {
  DirectionStats s;
  test::AllocationCounter counter;
  for (int i = 0; i < 10000; ++i) {
    s.on_received();
    s.on_forwarded(1000 * i);
    if (i % 1000 == 0) s.snapshot(true);
  }
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace amb::link
