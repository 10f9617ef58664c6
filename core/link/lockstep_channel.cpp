#include "core/link/lockstep_channel.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <stdexcept>

namespace amb::link {

namespace {
double checked_sample_time(double sample_time_s) {
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) {
    throw std::invalid_argument("LockstepChannel: sample_time_s must be > 0");
  }
  return sample_time_s;
}
}  // namespace

LockstepChannel::LockstepChannel(const LinkDirection& direction, std::uint64_t link_seed, Direction which,
                                 double sample_time_s)
    : direction_(direction),
      state_(direction.config(), link_seed, which),
      sample_time_s_(checked_sample_time(sample_time_s)),
      duplicate_steps_(lockstep_delay(direction.config().duplicate.delay_s, sample_time_s).steps) {}

LockstepDelay LockstepChannel::nominal() const noexcept {
  return lockstep_delay(direction_.nominal_delay_s(), sample_time_s_);
}

LockstepDelivery LockstepChannel::deliver(std::int64_t send_step) noexcept {
  assert(send_step >= last_send_step_);
  last_send_step_ = send_step;
  stats_.on_received();

  LockstepDelivery d;
  d.send_step = send_step;
  const MessageFate f = direction_.fate(static_cast<double>(send_step) * sample_time_s_, state_);
  d.fate = f.fate;
  if (f.fate == Fate::kLostOutage) {
    stats_.on_dropped_outage();
    return d;
  }
  if (f.fate == Fate::kLostRandom) {
    stats_.on_dropped_loss();
    return d;
  }
  const LockstepDelay rounded = lockstep_delay(f.delay_s, sample_time_s_);
  d.delay_s = f.delay_s;
  d.remainder_s = rounded.remainder_s;
  d.delivery_step = send_step + rounded.steps;
  if (direction_.config().jitter.order == OrderPolicy::kKeep) {
    d.delivery_step = std::max(d.delivery_step, last_delivery_step_);
  }
  last_delivery_step_ = std::max(last_delivery_step_, d.delivery_step);
  d.delay_steps = d.delivery_step - send_step;
  stats_.on_forwarded(std::llround(static_cast<double>(d.delay_steps) * sample_time_s_ * 1e9));
  if (f.duplicated) {
    d.duplicated = true;
    d.duplicate_step = d.delivery_step + duplicate_steps_;
    stats_.on_duplicated();
    stats_.on_forwarded(
        std::llround(static_cast<double>(d.duplicate_step - send_step) * sample_time_s_ * 1e9));
  }
  return d;
}

}  // namespace amb::link
