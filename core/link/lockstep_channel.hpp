#pragma once
// Lockstep timing (docs/architecture.md section 4): the link delays by whole samples. For each message sent at step
// k, deliver(k) says at which step it is delivered, or that it is lost, and whether a copy follows:
//
//   delay_s        = the message's delay (profile at send time k * Ts, plus jitter, clamped at 0)
//   delay_steps    = round(delay_s / Ts)                  (lockstep_delay(); remainder_s is what rounding
//   left) delivery_step  = k + delay_steps, and with order = "keep" at least the previous delivery step
//   duplicate_step = delivery_step + round(duplicate.delay_s / Ts)
//
// Statistics count a message as forwarded when deliver() decides it, with the delay it will experience,
// (delivery_step - k) * Ts.
//
// With a fixed delay and no impairments every message is delivered at exactly k + round(delay / Ts). The
// result depends only on the config, the seed and the sequence of send steps, never on the machine.
#include <cstdint>
#include <limits>

#include "core/link/delay_profile.hpp"
#include "core/link/impairments.hpp"
#include "core/link/link_direction.hpp"
#include "core/link/link_stats.hpp"

namespace amb::link {

struct LockstepDelivery {
  std::int64_t send_step = 0;
  Fate fate = Fate::kDelivered;
  std::int64_t delivery_step = 0;  // valid when delivered
  std::int64_t delay_steps = 0;    // delivery_step - send_step
  double delay_s = 0.0;            // before rounding
  double remainder_s = 0.0;        // delay_s - round(delay_s / Ts) * Ts
  bool duplicated = false;
  std::int64_t duplicate_step = 0;  // valid when duplicated

  bool delivered() const noexcept { return fate == Fate::kDelivered; }
};

class LockstepChannel {
 public:
  /// `direction` is copied. Throws std::invalid_argument unless sample_time_s > 0.
  LockstepChannel(const LinkDirection& direction, std::uint64_t link_seed, Direction which,
                  double sample_time_s);

  /// The fate of the message sent at `send_step` (non-decreasing from call to call; asserted).
  /// Updates the statistics. REAL-TIME SAFE.
  LockstepDelivery deliver(std::int64_t send_step) noexcept;

  /// The nominal delay in whole samples and its rounding remainder.
  LockstepDelay nominal() const noexcept;
  double sample_time_s() const noexcept { return sample_time_s_; }
  const LinkDirection& direction() const noexcept { return direction_; }

  DirectionStats& stats() noexcept { return stats_; }
  const DirectionStats& stats() const noexcept { return stats_; }

 private:
  LinkDirection direction_;
  ImpairmentState state_;
  double sample_time_s_;
  std::int64_t duplicate_steps_;
  std::int64_t last_send_step_ = std::numeric_limits<std::int64_t>::min();
  std::int64_t last_delivery_step_ = std::numeric_limits<std::int64_t>::min();
  DirectionStats stats_;
};

}  // namespace amb::link
