#pragma once
// Streaming statistics of one link direction, for the LinkStats topic (10 Hz) and summary.json.
//
// Delays go into a fixed log-linear histogram (the layout of HdrHistogram): values below 128 ns have a
// bucket each, and every octave [2^e, 2^(e+1)) ns above is split into 128 equal buckets, up to 2^37 ns
// (137 s; larger values land in the last bucket). A quantile is the midpoint of the bucket that holds the
// nearest-rank sample, clamped to the exact min and max seen, so its relative error is below 1/256
// (0.4 %). Memory is allocated once at construction; record() and the quantile queries never allocate.
//
// Counters: received = messages that entered the link; forwarded = messages released, copies included;
// dropped = lost to outage + random loss + full buffer; duplicated = copies made; late = (realtime)
// messages whose transport already exceeded the configured delay, released on arrival.
// Invariant once the link is empty: received = forwarded - duplicated + dropped.
#include <cstdint>
#include <vector>

namespace amb::link {

class DelayHistogram {
 public:
  DelayHistogram();

  /// Adds one delay (negative values count as 0). REAL-TIME SAFE.
  void record(std::int64_t delay_ns) noexcept;
  /// Forgets every value. REAL-TIME SAFE.
  void reset() noexcept;

  std::uint64_t count() const noexcept { return count_; }
  /// Nearest-rank quantile, q in [0, 1]; 0 when empty. REAL-TIME SAFE (one pass over the buckets).
  std::int64_t quantile_ns(double q) const noexcept;
  std::int64_t max_ns() const noexcept { return count_ ? max_ns_ : 0; }
  std::int64_t min_ns() const noexcept { return count_ ? min_ns_ : 0; }
  double mean_ns() const noexcept { return count_ ? sum_ns_ / static_cast<double>(count_) : 0.0; }

  static constexpr int kSubBucketBits = 7;
  static constexpr int kMaxExponent = 37;
  static std::size_t bucket_of(std::int64_t value_ns) noexcept;
  /// The [low, high) range of a bucket in ns.
  static std::int64_t bucket_low_ns(std::size_t bucket) noexcept;
  static std::int64_t bucket_high_ns(std::size_t bucket) noexcept;
  static std::size_t bucket_count() noexcept;

 private:
  std::vector<std::uint64_t> buckets_;
  std::uint64_t count_ = 0;
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
  double sum_ns_ = 0.0;
};

/// Message counts of one direction (see above).
struct LinkCounters {
  std::uint64_t received = 0;
  std::uint64_t forwarded = 0;
  std::uint64_t dropped_outage = 0;
  std::uint64_t dropped_loss = 0;
  std::uint64_t dropped_overflow = 0;
  std::uint64_t duplicated = 0;
  std::uint64_t late = 0;
};

/// One snapshot for the LinkStats topic. Delays in seconds; "window" = since the previous snapshot that
/// reset the window, "run" = since construction.
struct StatsSnapshot : LinkCounters {
  std::uint64_t dropped = 0;  // dropped_outage + dropped_loss + dropped_overflow
  std::uint64_t run_count = 0;
  double run_p50_s = 0.0;
  double run_p99_s = 0.0;
  double run_max_s = 0.0;
  double run_mean_s = 0.0;
  std::uint64_t window_count = 0;
  double window_p50_s = 0.0;
  double window_p99_s = 0.0;
  double window_max_s = 0.0;
};

class DirectionStats {
 public:
  // All REAL-TIME SAFE.
  void on_received() noexcept { ++counts_.received; }
  void on_dropped_outage() noexcept { ++counts_.dropped_outage; }
  void on_dropped_loss() noexcept { ++counts_.dropped_loss; }
  void on_dropped_overflow() noexcept { ++counts_.dropped_overflow; }
  void on_duplicated() noexcept { ++counts_.duplicated; }
  void on_late() noexcept { ++counts_.late; }
  /// A released message (original or copy) and the delay it experienced.
  void on_forwarded(std::int64_t delay_ns) noexcept;

  /// Counters and delay quantiles; `reset_window` starts a new window. REAL-TIME SAFE (bounded time).
  StatsSnapshot snapshot(bool reset_window) noexcept;

  const DelayHistogram& run() const noexcept { return run_; }
  const DelayHistogram& window() const noexcept { return window_; }

 private:
  LinkCounters counts_;
  DelayHistogram run_;
  DelayHistogram window_;
};

}  // namespace amb::link
