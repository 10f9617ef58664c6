#pragma once
// Streaming statistics of one link direction, for the LinkStats topic (10 Hz) and summary.json.
//
// Delays go into a fixed log-linear histogram (amb::BasicLatencyHistogram, the layout of HdrHistogram):
// values below 256 ns have a bucket each, and every octave [2^e, 2^(e+1)) ns above is split into 128 equal
// buckets, up to 2^38 ns (275 s; larger values land in the last bucket). A quantile is the upper edge of
// the bucket that holds the nearest-rank sample, clamped to the exact maximum: never below the exact
// quantile, and above it by less than 1/128 (0.8 %). The buckets are a fixed array in the object; record()
// and the quantile queries never allocate.
//
// Counters: received = messages that entered the link; forwarded = messages released, copies included;
// dropped = lost to outage + random loss + full buffer; duplicated = copies made; late = (realtime)
// messages whose transport already exceeded the configured delay, released on arrival.
// Invariant once the link is empty: received = forwarded - duplicated + dropped.
#include <atomic>
#include <cstdint>

#include "core/util/latency_histogram.hpp"

namespace amb::link {

/// A link delay histogram (layout and quantiles: core/util/latency_histogram.hpp).
using DelayHistogram = BasicLatencyHistogram<7, 31, std::uint64_t>;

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

/// Threading: each counter has one writer thread (realtime: the reception thread counts what enters and
/// what is lost on the way in, the release side what leaves and the delay histograms); snapshot() may run
/// on the release side while the reception thread counts. The counters are atomics for that (relaxed
/// increments, a few ns each); the histograms belong to the thread that calls on_forwarded() and
/// snapshot().
class DirectionStats {
 public:
  // All REAL-TIME SAFE.
  void on_received() noexcept { bump(received_); }
  void on_dropped_outage() noexcept { bump(dropped_outage_); }
  void on_dropped_loss() noexcept { bump(dropped_loss_); }
  void on_dropped_overflow() noexcept { bump(dropped_overflow_); }
  void on_duplicated() noexcept { bump(duplicated_); }
  void on_late() noexcept { bump(late_); }
  /// A released message (original or copy) and the delay it experienced.
  void on_forwarded(std::int64_t delay_ns) noexcept;

  /// Counters and delay quantiles; `reset_window` starts a new window. REAL-TIME SAFE (bounded time).
  StatsSnapshot snapshot(bool reset_window) noexcept;
  LinkCounters counters() const noexcept;

  const DelayHistogram& run() const noexcept { return run_; }
  const DelayHistogram& window() const noexcept { return window_; }

 private:
  // An atomic that copies (a channel is built by value, then moved into place before any thread runs).
  struct Counter {
    std::atomic<std::uint64_t> v{0};
    Counter() = default;
    Counter(const Counter& o) noexcept : v(o.load()) {}
    Counter& operator=(const Counter& o) noexcept {
      v.store(o.load(), std::memory_order_relaxed);
      return *this;
    }
    std::uint64_t load() const noexcept { return v.load(std::memory_order_relaxed); }
  };
  static void bump(Counter& c) noexcept { c.v.fetch_add(1, std::memory_order_relaxed); }

  Counter received_, forwarded_, dropped_outage_, dropped_loss_, dropped_overflow_, duplicated_, late_;
  DelayHistogram run_;
  DelayHistogram window_;
};

}  // namespace amb::link
