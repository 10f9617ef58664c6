#pragma once
// How the realtime loop of amb-link meets an absolute release deadline without spinning away a core
// (docs/architecture.md section 4, realtime mode). A blocking wait (a WaitSet with a timeout, clock_nanosleep) returns
// late by the wakeup latency of the host; spinning on the clock does not, but burns CPU. So the loop blocks
// until lead_ns() before the deadline and spins only the rest. The lead adapts to what the host does:
//
//   lead = clamp(quantile_q(recent wakeup latencies) + margin, min_lead, min(max_lead, spin_budget * gap))
//
// where the wakeup latencies are those of timed-out waits (woke - requested) and gap is the mean time
// between releases (an EWMA). The cap spin_budget * gap bounds the time spent spinning to that fraction of
// the loop's time however fast the samples come: at 12 kHz each way (a release every ~42 us) it wins over
// the quantile, and releases are then late by what the wakeup latency exceeds the lead.
//
//   WakePacer pacer;                                           // configure
//   if (!pacer.should_spin(now, due)) {
//     const std::int64_t wake = pacer.block_until_ns(due);
//     if (waitset.wait(wake - now) timed out) pacer.on_timed_wake(wake, monotonic_ns());
//   } else {
//     spin until due; release; pacer.on_release(due);
//   }
//
// Pure logic on a clock the caller passes in (tested with synthetic latencies). Allocates nothing after
// construction.
#include <array>
#include <cstddef>
#include <cstdint>

namespace amb::link {

class WakePacer {
 public:
  struct Options {
    double quantile = 0.9;                 // of the recent wakeup latencies the lead covers, in (0, 1]
    std::int64_t margin_ns = 2000;         // added to that quantile
    std::int64_t min_lead_ns = 2000;       // the lead is never below this
    std::int64_t max_lead_ns = 100000;     // ... nor above this
    double spin_budget = 0.15;             // spin at most this fraction of the mean time between releases
    std::int64_t initial_lead_ns = 40000;  // until kMinSamples latencies were seen
  };
  static constexpr std::size_t kWindow = 128;      // latencies kept
  static constexpr std::size_t kMinSamples = 8;    // before the quantile is trusted
  static constexpr std::size_t kUpdateEvery = 16;  // latencies between two quantile updates

  /// Configure step. Throws std::invalid_argument naming the option when an option is out of range.
  explicit WakePacer(const Options& options);
  WakePacer() : WakePacer(Options{}) {}

  /// True when the deadline is too close to block for: spin to it. REAL-TIME SAFE.
  bool should_spin(std::int64_t now_ns, std::int64_t deadline_ns) const noexcept {
    return deadline_ns - now_ns <= lead_ns_;
  }
  /// When a blocking wait for `deadline_ns` should time out. REAL-TIME SAFE.
  std::int64_t block_until_ns(std::int64_t deadline_ns) const noexcept { return deadline_ns - lead_ns_; }

  /// A blocking wait asked to wake at `requested_ns` timed out and the caller runs again at `woke_ns`.
  /// Negative latencies (an early return) count as 0. REAL-TIME SAFE.
  void on_timed_wake(std::int64_t requested_ns, std::int64_t woke_ns) noexcept;
  /// The loop spun to a release due at `release_ns` (once per spin, however many messages it released;
  /// in time order). REAL-TIME SAFE.
  void on_release(std::int64_t release_ns) noexcept;

  std::int64_t lead_ns() const noexcept { return lead_ns_; }
  /// The quantile of the latencies (0 before kMinSamples were seen).
  std::int64_t latency_quantile_ns() const noexcept { return quantile_ns_; }
  /// Mean time between two spins (0 before two).
  std::int64_t mean_gap_ns() const noexcept { return static_cast<std::int64_t>(gap_ns_); }
  std::size_t latency_count() const noexcept { return count_; }

 private:
  void update_quantile() noexcept;
  void update_lead() noexcept;

  Options o_;
  std::array<std::int64_t, kWindow> ring_{};
  std::array<std::int64_t, kWindow> scratch_{};
  std::size_t count_ = 0, next_ = 0, since_update_ = 0;
  std::int64_t quantile_ns_ = 0;
  std::int64_t lead_ns_ = 0;
  std::int64_t last_release_ns_ = 0;
  bool have_release_ = false;
  std::size_t gaps_seen_ = 0;
  double gap_ns_ = 0.0;
};

}  // namespace amb::link
