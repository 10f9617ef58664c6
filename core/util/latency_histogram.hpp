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
// Bins are log-linear (HdrHistogram's layout), `SubBits` bits of resolution: exact below 2^(SubBits+1) ns,
// then 2^SubBits bins per power of two up to 2^(SubBits+Octaves) ns; larger values land in the last bin and
// the exact maximum and minimum are kept apart. LatencyHistogram (loop timing): 5 bits, 32 bins per
// octave, any value up to 2^30 ns (1.07 s) within 1/32 (3 %). The link's delay statistics
// (core/link/link_stats.hpp) use 7 bits (within 1/128) up to 2^38 ns (275 s), with 64-bit counts.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace amb {

template <int SubBits, int Octaves, typename Count = std::uint32_t>
class BasicLatencyHistogram {
 public:
  static constexpr int kSubBits = SubBits;
  static constexpr int kOctaves = Octaves;
  static constexpr std::size_t kSub = std::size_t{1} << kSubBits;
  static constexpr std::size_t kBins = kSub * (kOctaves + 1);

  /// Counts one value in nanoseconds; negative values count as 0. REAL-TIME SAFE.
  void record(std::int64_t ns) noexcept {
    const std::int64_t v = ns > 0 ? ns : 0;
    ++bins_[index(static_cast<std::uint64_t>(v))];
    if (count_ == 0 || v > max_ns_) max_ns_ = v;
    if (count_ == 0 || v < min_ns_) min_ns_ = v;
    ++count_;
    sum_ns_ += static_cast<double>(v);
  }
  /// Forgets every value. REAL-TIME SAFE.
  void reset() noexcept {
    bins_.fill(0);
    count_ = 0;
    min_ns_ = max_ns_ = 0;
    sum_ns_ = 0.0;
  }

  std::uint64_t count() const noexcept { return count_; }
  std::int64_t max_ns() const noexcept { return count_ == 0 ? 0 : max_ns_; }
  std::int64_t min_ns() const noexcept { return count_ == 0 ? 0 : min_ns_; }
  double mean_ns() const noexcept { return count_ == 0 ? 0.0 : sum_ns_ / static_cast<double>(count_); }
  std::uint64_t bin(std::size_t i) const noexcept { return bins_[i]; }

  /// The smallest bin upper edge below which a fraction q of the values lie (nearest rank; the maximum for
  /// q >= 1, 0 when empty). Within one bin of the exact quantile, never below it, never above the maximum.
  /// REAL-TIME SAFE (one pass over the bins).
  std::int64_t quantile_ns(double q) const noexcept {
    if (count_ == 0) return 0;
    if (!(q < 1.0)) return max_ns_;
    const double target = std::max(1.0, std::ceil(std::max(0.0, q) * static_cast<double>(count_)));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      seen += bins_[i];
      if (static_cast<double>(seen) >= target) {
        const std::uint64_t upper = i + 1 < kBins ? lower_ns(i + 1) - 1 : static_cast<std::uint64_t>(max_ns_);
        return std::min(static_cast<std::int64_t>(upper), max_ns_);
      }
    }
    return max_ns_;
  }

  /// The lower edge of bin i, in ns.
  static constexpr std::uint64_t lower_ns(std::size_t i) noexcept {
    if (i < 2 * kSub) return i;
    const std::size_t shift = i / kSub - 1;
    return static_cast<std::uint64_t>(kSub + i % kSub) << shift;
  }
  /// The bin a value in ns falls into.
  static constexpr std::size_t index(std::uint64_t v) noexcept {
    if (v < 2 * kSub) return static_cast<std::size_t>(v);
    const int msb = 63 - __builtin_clzll(v);
    const int shift = msb - kSubBits;
    if (shift >= kOctaves) return kBins - 1;
    return static_cast<std::size_t>(shift + 1) * kSub + static_cast<std::size_t>((v >> shift) - kSub);
  }

 private:
  std::array<Count, kBins> bins_{};
  std::uint64_t count_ = 0;
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
  double sum_ns_ = 0.0;
};

/// Loop timing: 5 bits, up to 2^30 ns, 32-bit counts (small enough to cross a TripleBuffer often).
using LatencyHistogram = BasicLatencyHistogram<5, 25>;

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
