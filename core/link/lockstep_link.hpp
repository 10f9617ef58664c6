#pragma once
// The cable in lockstep mode, shared by amb-link and amb-sim so that both resolve exactly the same
// command for every rig step (the bit-identical contract of docs/architecture.md section 4).
//
// Time is the sample index. Sensor sample f leaves the rig at step f and reaches the shore at step
// f + up(f) (or is lost); the command computed from it leaves the shore then and reaches the rig at
// s + dn(s); it is applied one computation sample later:  apply_step = f + up(f) + dn(.) + 1.
//
// The rig applies at step j the newest command (largest from_step) whose apply_step <= j, and holds
// the previous one when nothing new is due (zero-order hold across lost commands). Step j is *resolved*
// once every sample f <= j - min_loop_steps has been dealt with (its command processed, or the sample
// lost on the uplink), since no later sample can produce a command due at j. The link emits exactly one
// RigCommand per rig step, in order, as soon as the step is resolved; with a constant delay of L
// samples the rig may therefore run L steps ahead of the shore.
//
// All methods are real-time safe once constructed (fixed-capacity storage).
#include <cstdint>
#include <deque>
#include <vector>

#include "core/link/link_config.hpp"
#include "core/link/lockstep_channel.hpp"
#include "core/util/channels.hpp"

namespace amb::link {

struct RigCommand {
  std::int64_t apply_step = 0;
  std::int64_t from_step = -1;  // -1: no command yet (zero output)
  ChannelVector command_V;
  std::uint32_t flags = 0;         // amb::msg::kCommand* bits of the applied command
  bool held = false;               // no new command was due at this step
  std::int64_t link_delay_ns = 0;  // downlink delay the applied command experienced
  std::uint32_t forecast_index = 0;  // realtime: 0, the command itself; i > 0: the i-th entry of the
                                     // forecast of command from_step (command_V holds that entry)
};

struct HopFate {
  bool delivered = true;
  bool duplicated = false;
  std::int64_t delay_steps = 0;
  std::int64_t delay_ns = 0;
};

class LockstepLink {
 public:
  LockstepLink(const link::LinkConfig& config, double sample_time_s, int min_loop_steps, std::size_t channels,
               std::size_t capacity = 65536);

  /// Uplink fate of sensor sample f (f = 0, 1, 2, ... in order). REAL-TIME SAFE.
  HopFate on_sensor(std::int64_t f) noexcept;
  /// The shore's command computed from sample f (only for delivered samples, in order). REAL-TIME SAFE.
  HopFate on_command(std::int64_t f, const ChannelVector& command_V, std::uint32_t flags) noexcept;
  /// Pops the next resolved rig step, if any. REAL-TIME SAFE.
  bool next_rig_command(RigCommand& out) noexcept;

  link::LockstepChannel& uplink() { return up_; }
  link::LockstepChannel& downlink() { return dn_; }

 private:
  struct Pending {
    std::int64_t apply_step;
    std::int64_t from_step;
    ChannelVector command_V;
    std::uint32_t flags;
    std::int64_t delay_ns;
  };
  void mark_processed(std::int64_t f) noexcept;
  /// One hop's fate from its channel's delivery (the delay in ns of its whole samples).
  HopFate fate_of(const link::LockstepDelivery& d) const noexcept;

  link::LockstepChannel up_;
  link::LockstepChannel dn_;
  double ts_;
  int min_loop_;
  std::size_t channels_;
  std::vector<std::int64_t> shore_step_;  // ring: shore arrival step of sample f
  std::vector<std::uint8_t> processed_;   // ring: sample f dealt with
  std::size_t ring_;
  std::int64_t watermark_ = 0;    // every f < watermark_ is processed
  std::vector<Pending> pending_;  // unordered, bounded
  std::size_t pending_count_ = 0;
  std::int64_t next_step_ = 0;  // next rig step to resolve
  RigCommand current_;
};

}  // namespace amb::link
