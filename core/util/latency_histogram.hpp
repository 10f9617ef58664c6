#pragma once
// Timing of a real-time loop as fixed-size histograms: how late each iteration woke against its deadline,
// and how long its work took. Recording is a few integer operations on a preallocated array, so a loop can
// record every iteration; quantiles are read by another thread from a copy (handed over in a TripleBuffer
// every 100 ms), never on the loop.
//
//   LoopTimingHistograms t;                    // a member of the loop
//   t.wake.record(woke_ns - deadline_ns);      // each iteration, REAL-TIME SAFE
//   t.cost.record(done_ns - woke_ns);
//   ++t.iterations; if (late) ++t.behind_schedule;
//   const LoopTimingSummary s = summarize(t);  // the housekeeping thread, from its copy
//
// Bins are log-linear (HdrHistogram's layout): exact below 32 ns, then 32 bins per power of two, so any
// value up to 2^29 ns (0.54 s) is known within 1/32 (3 %); larger values land in the last bin and the exact
// maximum is kept apart.
#include <array>
#include <cstddef>
#include <cstdint>

namespace amb {

class LatencyHistogram {
 public:
  static constexpr int kSubBits = 5;  // 32 bins per octave
  static constexpr int kOctaves = 25;
  static constexpr std::size_t kSub = std::size_t{1} << kSubBits;
  static constexpr std::size_t kBins = kSub * (kOctaves + 1);

  /// Counts one value in nanoseconds; negative values count as 0. REAL-TIME SAFE.
  void record(std::int64_t ns) noexcept {
    const std::uint64_t v = ns > 0 ? static_cast<std::uint64_t>(ns) : 0;
    ++bins_[index(v)];
    ++count_;
    if (ns > max_ns_) max_ns_ = ns;
  }

  std::uint64_t count() const noexcept { return count_; }
  std::int64_t max_ns() const noexcept { return count_ == 0 ? 0 : max_ns_; }
  std::uint64_t bin(std::size_t i) const noexcept { return bins_[i]; }

  /// The smallest bin upper edge below which a fraction q of the values lie (the maximum for q >= 1, 0 when
  /// empty). Within 1/32 of the exact quantile, never below it, never above the maximum.
  std::int64_t quantile_ns(double q) const noexcept;

  /// The lower edge of bin i, in ns.
  static std::uint64_t lower_ns(std::size_t i) noexcept {
    if (i < 2 * kSub) return i;
    const std::size_t shift = i / kSub - 1;
    return static_cast<std::uint64_t>(kSub + i % kSub) << shift;
  }
  /// The bin a value in ns falls into.
  static std::size_t index(std::uint64_t v) noexcept {
    if (v < 2 * kSub) return static_cast<std::size_t>(v);
    const int msb = 63 - __builtin_clzll(v);
    const int shift = msb - kSubBits;
    if (shift >= kOctaves) return kBins - 1;
    return static_cast<std::size_t>(shift + 1) * kSub + static_cast<std::size_t>((v >> shift) - kSub);
  }

 private:
  std::array<std::uint32_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

/// What one loop records: per iteration its wake-up latency (how late it started against its deadline or
/// against the arrival that woke it) and its cost (the work until it went back to sleep).
struct LoopTimingHistograms {
  LatencyHistogram wake;
  LatencyHistogram cost;
  std::uint64_t iterations = 0;
  std::uint64_t behind_schedule = 0;  // iterations that started more than one period after their deadline
};

/// Quantiles of a LoopTimingHistograms, in seconds.
struct LoopTimingSummary {
  std::uint64_t iterations = 0;
  std::uint64_t behind_schedule = 0;
  double wake_p50_s = 0.0, wake_p99_s = 0.0, wake_p999_s = 0.0, wake_max_s = 0.0;
  double cost_p50_s = 0.0, cost_p99_s = 0.0, cost_p999_s = 0.0, cost_max_s = 0.0;
};

LoopTimingSummary summarize(const LoopTimingHistograms& h) noexcept;

}  // namespace amb
