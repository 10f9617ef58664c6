#pragma once
// Timing helpers of the link's realtime loop (docs/architecture.md section 4, realtime mode): waking at
// absolute deadlines on CLOCK_MONOTONIC, and estimating the DDS transport latency of one hop so that the link
// can release a sample that much early and the delay it experiences end to end (rig stamp to shore reception)
// is the configured one.
//
//   raise_realtime_priority(40);               // configure: SCHED_FIFO if permitted, else stays as it is
//   lock_memory();                             // configure: no page faults later, if permitted
//   HopLatencyEstimator hop;                   // one per direction
//   hop.add(arrival_ns - sample.stamp_ns);     // on every arrival whose stamp is on this clock
//   channel.schedule(sample, arrival_ns, sample.stamp_ns - hop.estimate_ns());
//
// and deciding who releases a message when (plan_release, plan_backstop): the arrivals carry the releases
// while they come fast enough, a sleeping backstop thread releases what no arrival carried.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

namespace amb::linkemu {

/// Asks for SCHED_FIFO at `priority` for the calling thread and a 1 ns timer slack (finer sleeps). Without
/// the privilege (no CAP_SYS_NICE, no RLIMIT_RTPRIO) the policy stays as it was; the result says which.
/// Configure step: not real-time safe (it builds a string). Never throws.
std::string raise_realtime_priority(int priority) noexcept;

/// A 1 ns timer slack for the calling thread, so that its timed sleeps end when asked (SCHED_OTHER's
/// default slack lets the kernel wake it up to 50 us late). Configure step. Never throws.
void fine_timer_slack() noexcept;

/// Locks the pages the process has mapped now (mlockall(MCL_CURRENT)), so that the loop does not page
/// fault on them later; not MCL_FUTURE, which would make later allocations fail under a small
/// RLIMIT_MEMLOCK. Says what it did. Configure step (builds a string). Never throws.
std::string lock_memory() noexcept;

/// Sleeps until `deadline_ns` on CLOCK_MONOTONIC: clock_nanosleep(TIMER_ABSTIME) to deadline_ns - spin_ns,
/// then spins on the clock for the rest (a sleep wakes a few microseconds late; a spin does not).
/// Returns the time it returned at (>= deadline_ns). REAL-TIME SAFE.
std::int64_t sleep_until_ns(std::int64_t deadline_ns, std::int64_t spin_ns) noexcept;

/// The median of the last kWindow one-hop transport latencies (reception minus the sender's stamp, both on
/// the same CLOCK_MONOTONIC). The link's egress hop is the same kind of hop as its ingress hop (same host,
/// same type, same transport), so this median also estimates the egress latency it compensates for.
/// Values outside [0, kMaxHop_ns] (stamps from another clock) are ignored. Allocates nothing.
class HopLatencyEstimator {
 public:
  static constexpr std::size_t kWindow = 255;
  static constexpr std::int64_t kMaxHop_ns = 10'000'000;

  /// REAL-TIME SAFE (a median of 255 values every 32 calls).
  void add(std::int64_t hop_ns) noexcept;
  /// 0 until 8 latencies were seen. REAL-TIME SAFE.
  std::int64_t estimate_ns() const noexcept { return estimate_ns_; }
  std::size_t count() const noexcept { return count_; }

 private:
  void update() noexcept;

  std::array<std::int64_t, kWindow> ring_{};
  std::array<std::int64_t, kWindow> scratch_{};
  std::size_t count_ = 0;
  std::size_t next_ = 0;
  std::size_t since_update_ = 0;
  std::int64_t estimate_ns_ = 0;
};

/// "Nothing due" for the plans below (the same value as link::kNever).
inline constexpr std::int64_t kNothingDue = std::numeric_limits<std::int64_t>::max();

/// What the link knows, at a release pass, of the reception callbacks of one direction: when the last one
/// began and the median gap between consecutive ones (0 until measured).
struct CarrierState {
  std::int64_t last_ns = 0;
  std::int64_t interval_ns = 0;
};

/// A direction carries releases at `now_ns` when its callbacks come at most `carry_max_interval_ns` apart
/// (median) and its last one began at most kCarrierStaleIntervals of its intervals ago (it has not stopped).
/// 0 disables carrying.
inline constexpr std::int64_t kCarrierStaleIntervals = 4;
bool carries(const CarrierState& c, std::int64_t now_ns, std::int64_t carry_max_interval_ns) noexcept;

/// A release pass (on an arrival, or the backstop's) releases every message due at or before
/// `release_until_ns`:
///   carried  (some direction carries): now + (N - now) / 2, N = the earliest predicted next callback of
///            a carrying direction (last + interval, at least now). A message due before the midpoint
///            between now and N is closer to now than to the next carrier, so it goes now: a carried
///            release is off its due time by at most half the carriers' interval (42 us at 12 kHz);
///   timed    otherwise: now + wake_lead_ns, as the backstop's timed sleeps are asked early by that much.
struct ReleasePlan {
  bool carried = false;
  std::int64_t release_until_ns = 0;
};
ReleasePlan plan_release(std::int64_t now_ns, const std::array<CarrierState, 2>& carriers,
                         std::int64_t carry_max_interval_ns, std::int64_t wake_lead_ns) noexcept;

/// What the backstop (the release thread) sleeps to after a pass, and the post threshold it publishes (a
/// pass on a reception thread posts its semaphore when it leaves a message due before `post_before_ns`):
///   carried  deadline = max(next_due, now) + grace (or now + grace with nothing due), post_before =
///            deadline - grace: the arrivals release; the backstop only looks, once per grace, for what an
///            arrival did not carry (an outage, the end of a stream), which then waits at most a grace;
///   timed    deadline = next_due - wake_lead, post_before = next_due: one timed wake per release.
/// Both are capped by `next_stats_ns` (the 100 ms statistics snapshot). All REAL-TIME SAFE.
struct BackstopPlan {
  bool carried = false;
  std::int64_t deadline_ns = 0;
  std::int64_t post_before_ns = 0;
};
BackstopPlan plan_backstop(std::int64_t now_ns, std::int64_t next_due_ns, std::int64_t next_stats_ns,
                           bool carried, std::int64_t wake_lead_ns, std::int64_t grace_ns) noexcept;

}  // namespace amb::linkemu
