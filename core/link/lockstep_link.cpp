#include "core/link/lockstep_link.hpp"

#include <cassert>

#include "core/link/link_direction.hpp"

namespace amb::link {

namespace {
constexpr std::uint32_t kCommandLinkDropped = 1;  // amb::msg::kCommandLinkDropped
constexpr std::uint32_t kCommandDuplicate = 2;    // amb::msg::kCommandDuplicate
}  // namespace

LockstepLink::LockstepLink(const link::LinkConfig& config, double sample_time_s, int min_loop_steps,
                           std::size_t channels, std::size_t capacity)
    : up_(link::LinkDirection(config.uplink, "link.uplink"), config.seed, link::Direction::kUplink,
          sample_time_s),
      dn_(link::LinkDirection(config.downlink, "link.downlink"), config.seed, link::Direction::kDownlink,
          sample_time_s),
      ts_(sample_time_s),
      min_loop_(min_loop_steps < 1 ? 1 : min_loop_steps),
      channels_(channels),
      shore_step_(capacity, 0),
      processed_(capacity, 0),
      ring_(capacity),
      pending_(capacity) {
  current_.command_V.size = channels_;
}

void LockstepLink::mark_processed(std::int64_t f) noexcept {
  processed_[static_cast<std::size_t>(f) % ring_] = 1;
  while (processed_[static_cast<std::size_t>(watermark_) % ring_] != 0) {
    processed_[static_cast<std::size_t>(watermark_) % ring_] = 0;
    ++watermark_;
  }
}

HopFate LockstepLink::fate_of(const link::LockstepDelivery& d) const noexcept {
  HopFate h;
  h.delivered = d.delivered();
  h.duplicated = d.duplicated;
  h.delay_steps = d.delay_steps;
  h.delay_ns = static_cast<std::int64_t>(static_cast<double>(d.delay_steps) * ts_ * 1e9 + 0.5);
  return h;
}

HopFate LockstepLink::on_sensor(std::int64_t f) noexcept {
  const link::LockstepDelivery d = up_.deliver(f);
  const HopFate h = fate_of(d);
  if (h.delivered) {
    shore_step_[static_cast<std::size_t>(f) % ring_] = d.delivery_step;
  } else {
    mark_processed(f);
  }
  return h;
}

HopFate LockstepLink::on_command(std::int64_t f, const ChannelVector& u, std::uint32_t flags) noexcept {
  const std::int64_t send = shore_step_[static_cast<std::size_t>(f) % ring_];
  const link::LockstepDelivery d = dn_.deliver(send);
  const HopFate h = fate_of(d);
  auto push = [&](std::int64_t apply, std::uint32_t extra) {
    if (pending_count_ >= pending_.size()) return;  // bounded: beyond capacity the command is lost
    pending_[pending_count_++] = Pending{apply, f, u, flags | extra, h.delay_ns};
  };
  if (h.delivered) {
    push(d.delivery_step + 1, 0);
    if (d.duplicated) push(d.duplicate_step + 1, kCommandDuplicate);
  }
  mark_processed(f);
  return h;
}

bool LockstepLink::next_rig_command(RigCommand& out) noexcept {
  const std::int64_t j = next_step_;
  // Step j is resolved when every sample f <= j - min_loop has been processed.
  if (j - min_loop_ >= watermark_) return false;
  // Newest command due at j.
  std::int64_t best = -1;
  std::size_t best_i = 0;
  for (std::size_t i = 0; i < pending_count_; ++i) {
    if (pending_[i].apply_step <= j && pending_[i].from_step > best) {
      best = pending_[i].from_step;
      best_i = i;
    }
  }
  const bool fresh = best > current_.from_step;
  if (fresh) {
    const Pending& p = pending_[best_i];
    current_.from_step = p.from_step;
    current_.command_V = p.command_V;
    current_.flags = p.flags;
    current_.link_delay_ns = p.delay_ns;
  }
  // Drop what can never be applied any more: due now or earlier, and not newer than the current one.
  std::size_t k = 0;
  for (std::size_t i = 0; i < pending_count_; ++i) {
    if (!(pending_[i].apply_step <= j || pending_[i].from_step <= current_.from_step))
      pending_[k++] = pending_[i];
  }
  pending_count_ = k;
  current_.apply_step = j;
  current_.held = !fresh;
  out = current_;
  // A held step carries the "link dropped" flag, so the rig (and the log) can count holds.
  if (out.held) out.flags |= kCommandLinkDropped;
  ++next_step_;
  return true;
}

}  // namespace amb::link
