#pragma once
// Realtime timing (docs/architecture.md section 4): a delay line keyed by absolute release time in ns on
// CLOCK_MONOTONIC. The caller owns the clock: every method takes the time as an argument, so the logic is
// tested with synthetic clocks and the process sleeps until next_release_ns() (clock_nanosleep with
// TIMER_ABSTIME).
//
//   RealtimeChannel<Sample> up(direction, cfg.seed, Direction::kUplink, cfg.realtime, capacity);  //
//   configure up.start(now_ns());                                   // t = 0 of profiles and outages
//   up.schedule(sample, now_ns(), sample.stamp_ns);       // on every received message
//   Released<Sample> r;
//   while (up.pop_due(now_ns(), r)) publish(r.message);   // at or after next_release_ns()
//
// Release time of a message (all in ns):
//   base    = source_stamp_ns   if time_base = "source_stamp" and the stamp is plausible: not kNoStamp, not
//                               after the arrival, and at most max_source_age_s old. This is right when
//                               sender and link share CLOCK_MONOTONIC (same host), and then the configured
//                               delay is met exactly however long the DDS transport took;
//           arrival_ns - transport_estimate   otherwise (the estimate defaults to 0: release after arrival)
//   release = base + round(delay_s * 1e9), delay_s from LinkDirection::fate() with t = (base - epoch) s;
//             never before the arrival (then the message counts as late);
//             with order = "keep", never before the previous original's release.
// A copy made by duplication is released duplicate.delay_s after its original (a copy that finds the line
// full is simply not made).
//
// Threading: schedule() = decide() + enqueue(). decide() (model, random state, order policy) may run on
// one thread, the reception, and enqueue(), pop_due() and stats().snapshot() (the delay line, the delay
// histograms) on the release side, one thread at a time (amb-link: whichever holds the release side's
// try-lock, a reception thread or the backstop, link_emulator/link_loop.hpp); the message and its
// Decision cross between them through a single-producer single-consumer queue. Capacity is fixed at
// construction; when it is full a message is dropped and counted as overflow, never allocated for.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "core/link/impairments.hpp"
#include "core/link/link_config.hpp"
#include "core/link/link_direction.hpp"
#include "core/link/link_stats.hpp"

namespace amb::link {

/// "No source stamp" for schedule().
inline constexpr std::int64_t kNoStamp = std::numeric_limits<std::int64_t>::min();
/// next_release_ns() of an empty line.
inline constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

template <typename Msg>
struct Released {
  Msg message{};
  std::int64_t release_ns = 0;  // when it was due
  std::int64_t base_ns = 0;     // what the delay was counted from
  std::int64_t delay_ns = 0;    // release_ns - base_ns: the delay it experienced
  bool duplicate = false;       // a copy made by the link
};

/// A fixed-capacity priority queue of messages ordered by (release time, order of insertion): messages due
/// at the same time leave in the order they came. Allocates only at construction.
template <typename Msg>
class DelayLine {
  static_assert(std::is_default_constructible_v<Msg> && std::is_copy_assignable_v<Msg>,
                "messages are copied into preallocated slots");

 public:
  explicit DelayLine(std::size_t capacity) : slots_(capacity) {
    if (capacity == 0 || capacity > std::numeric_limits<std::uint32_t>::max()) {
      throw std::invalid_argument("DelayLine: capacity must be in [1, 2^32)");
    }
    heap_.reserve(capacity);
    free_.reserve(capacity);
    for (std::size_t i = capacity; i-- > 0;) free_.push_back(static_cast<std::uint32_t>(i));
  }

  /// Adds a message; false (and nothing stored) when full. REAL-TIME SAFE.
  bool push(const Msg& message, std::int64_t release_ns, std::int64_t base_ns, bool duplicate) noexcept {
    if (free_.empty()) return false;
    const std::uint32_t slot = free_.back();
    free_.pop_back();
    Released<Msg>& r = slots_[slot];
    r.message = message;
    r.release_ns = release_ns;
    r.base_ns = base_ns;
    r.delay_ns = release_ns - base_ns;
    r.duplicate = duplicate;
    heap_.push_back(Key{release_ns, next_sequence_++, slot});
    std::push_heap(heap_.begin(), heap_.end(), Later{});
    return true;
  }

  /// Moves the earliest message due at `now_ns` (release_ns <= now_ns) into `out`; false if none is due.
  /// REAL-TIME SAFE.
  bool pop_due(std::int64_t now_ns, Released<Msg>& out) noexcept {
    if (heap_.empty() || heap_.front().release_ns > now_ns) return false;
    std::pop_heap(heap_.begin(), heap_.end(), Later{});
    const std::uint32_t slot = heap_.back().slot;
    heap_.pop_back();
    out = slots_[slot];
    free_.push_back(slot);
    return true;
  }

  std::int64_t next_release_ns() const noexcept { return heap_.empty() ? kNever : heap_.front().release_ns; }
  std::size_t size() const noexcept { return heap_.size(); }
  std::size_t capacity() const noexcept { return slots_.size(); }
  std::size_t free_slots() const noexcept { return free_.size(); }

 private:
  struct Key {
    std::int64_t release_ns;
    std::uint64_t sequence;
    std::uint32_t slot;
  };
  // std::push_heap builds a max-heap; "later" as the order puts the earliest release on top.
  struct Later {
    bool operator()(const Key& a, const Key& b) const noexcept {
      return a.release_ns != b.release_ns ? a.release_ns > b.release_ns : a.sequence > b.sequence;
    }
  };

  std::vector<Released<Msg>> slots_;
  std::vector<Key> heap_;
  std::vector<std::uint32_t> free_;
  std::uint64_t next_sequence_ = 0;
};

enum class ScheduleResult { kScheduled, kLostOutage, kLostRandom, kOverflow };

/// One direction of the link in realtime mode: the model, its random state, the delay line and the
/// statistics. Msg is copied into preallocated slots; its copy must not allocate (a trivially copyable
/// struct, or an IDL type with only fixed-size members).
template <typename Msg>
class RealtimeChannel {
 public:
  /// Configure step (allocates, may throw): `direction` is copied; capacity 0 = recommended_capacity().
  RealtimeChannel(const LinkDirection& direction, std::uint64_t link_seed, Direction which,
                  const RealtimeConfig& config, double sample_time_s, std::size_t capacity = 0)
      : direction_(direction),
        state_(direction.config(), link_seed, which),
        time_base_(config.time_base),
        transport_estimate_ns_(to_ns(config.transport_estimate_s)),
        max_source_age_ns_(to_ns(config.max_source_age_s)),
        duplicate_ns_(to_ns(direction.config().duplicate.delay_s)),
        keep_order_(direction.config().jitter.order == OrderPolicy::kKeep),
        line_(capacity != 0         ? capacity
              : config.capacity > 0 ? static_cast<std::size_t>(config.capacity)
                                    : recommended_capacity(direction, checked(sample_time_s))) {}

  /// Sets t = 0 of the delay profile and the outage windows (default 0: call it before the first
  /// schedule()). REAL-TIME SAFE.
  void start(std::int64_t epoch_ns) noexcept { epoch_ns_ = epoch_ns; }

  /// A new measured upstream transport latency, used when the source stamp is not (see above).
  /// REAL-TIME SAFE.
  void set_transport_estimate_ns(std::int64_t estimate_ns) noexcept {
    transport_estimate_ns_ = std::max<std::int64_t>(0, estimate_ns);
  }

  /// A message that arrived at `arrival_ns`, with the sender's stamp if it has one: decide() then
  /// enqueue(), on one thread. REAL-TIME SAFE.
  ScheduleResult schedule(const Msg& message, std::int64_t arrival_ns,
                          std::int64_t source_stamp_ns = kNoStamp) noexcept {
    const Decision d = decide(arrival_ns, source_stamp_ns);
    if (d.result != ScheduleResult::kScheduled) return d.result;
    return enqueue(message, d) ? ScheduleResult::kScheduled : ScheduleResult::kOverflow;
  }

  /// What happens to a message that arrived at `arrival_ns`: its fate and, if delivered, when it is due.
  /// Counts it as received (and lost or late). The reception side of the channel: the thread that calls it
  /// owns the model's random state and the order policy, and hands the message with its Decision to the
  /// release side (enqueue()), possibly on another thread. REAL-TIME SAFE.
  struct Decision {
    ScheduleResult result = ScheduleResult::kScheduled;
    std::int64_t release_ns = 0;
    std::int64_t base_ns = 0;
    bool duplicated = false;  // a copy follows duplicate.delay_s after the original
  };
  Decision decide(std::int64_t arrival_ns, std::int64_t source_stamp_ns = kNoStamp) noexcept {
    stats_.on_received();
    Decision d;
    const bool stamp_ok = time_base_ == TimeBase::kSourceStamp && source_stamp_ns != kNoStamp &&
                          source_stamp_ns <= arrival_ns && arrival_ns - source_stamp_ns <= max_source_age_ns_;
    d.base_ns = stamp_ok ? source_stamp_ns : arrival_ns - transport_estimate_ns_;
    const MessageFate f = direction_.fate(1e-9 * static_cast<double>(d.base_ns - epoch_ns_), state_);
    if (f.fate == Fate::kLostOutage) {
      stats_.on_dropped_outage();
      d.result = ScheduleResult::kLostOutage;
      return d;
    }
    if (f.fate == Fate::kLostRandom) {
      stats_.on_dropped_loss();
      d.result = ScheduleResult::kLostRandom;
      return d;
    }
    d.release_ns = d.base_ns + to_ns(f.delay_s);
    if (d.release_ns < arrival_ns) {
      d.release_ns = arrival_ns;
      stats_.on_late();
    }
    if (keep_order_) d.release_ns = std::max(d.release_ns, last_release_ns_);
    last_release_ns_ = std::max(last_release_ns_, d.release_ns);
    d.duplicated = f.duplicated;
    return d;
  }

  /// Puts a delivered message into the delay line at the time decide() gave it (and its copy, if any);
  /// false when the line is full (counted as overflow). The release side, with pop_due(). REAL-TIME SAFE.
  bool enqueue(const Msg& message, const Decision& d) noexcept {
    if (!line_.push(message, d.release_ns, d.base_ns, false)) {
      stats_.on_dropped_overflow();
      return false;
    }
    if (d.duplicated && line_.push(message, d.release_ns + duplicate_ns_, d.base_ns, true))
      stats_.on_duplicated();
    return true;
  }

  /// Releases the earliest message due at `now_ns` into `out`; false when none is due. Call in a loop.
  /// REAL-TIME SAFE.
  bool pop_due(std::int64_t now_ns, Released<Msg>& out) noexcept {
    if (!line_.pop_due(now_ns, out)) return false;
    stats_.on_forwarded(out.delay_ns);
    return true;
  }

  /// When the next message is due (kNever if none). REAL-TIME SAFE.
  std::int64_t next_release_ns() const noexcept { return line_.next_release_ns(); }
  std::size_t in_flight() const noexcept { return line_.size(); }
  std::size_t capacity() const noexcept { return line_.capacity(); }
  const LinkDirection& direction() const noexcept { return direction_; }

  DirectionStats& stats() noexcept { return stats_; }
  const DirectionStats& stats() const noexcept { return stats_; }

 private:
  static std::int64_t to_ns(double s) noexcept { return std::llround(s * 1e9); }
  static double checked(double sample_time_s) {
    if (!(sample_time_s > 0.0)) throw std::invalid_argument("RealtimeChannel: sample_time_s must be > 0");
    return sample_time_s;
  }

  LinkDirection direction_;
  ImpairmentState state_;
  TimeBase time_base_;
  std::int64_t transport_estimate_ns_;
  std::int64_t max_source_age_ns_;
  std::int64_t duplicate_ns_;
  bool keep_order_;
  std::int64_t epoch_ns_ = 0;
  std::int64_t last_release_ns_ = std::numeric_limits<std::int64_t>::min();
  DelayLine<Msg> line_;
  DirectionStats stats_;
};

}  // namespace amb::link
