#pragma once
// The cable emulator library in one include, with the few functions that join its parts for amb-link:
//
//   const LinkConfig cfg = parse_link_config(root["link"].as_table(), rig_ts, experiment_dir);  // configure
//   // lockstep:
//   LockstepChannel down = make_lockstep_channel(cfg, Direction::kDownlink);
//   const LockstepDelivery d = down.deliver(command.from_step);   // apply_step = d.delivery_step
//   // realtime:
//   auto up = make_realtime_channel<SensorSampleStruct>(cfg, Direction::kUplink);
//
// The config keys are documented in link_config.hpp.
#include "core/link/delay_profile.hpp"
#include "core/link/impairments.hpp"
#include "core/link/link_config.hpp"
#include "core/link/link_direction.hpp"
#include "core/link/link_stats.hpp"
#include "core/link/lockstep_channel.hpp"
#include "core/link/realtime_channel.hpp"

namespace amb::link {

/// The model of one direction of `config` (keys in messages: "link.uplink" / "link.downlink").
LinkDirection make_direction(const LinkConfig& config, Direction which);

/// A lockstep channel for one direction, seeded from config.seed, rounding with config.sample_time_s.
LockstepChannel make_lockstep_channel(const LinkConfig& config, Direction which);

/// A realtime channel for one direction; capacity from config.realtime.capacity (0 = recommended).
template <typename Msg>
RealtimeChannel<Msg> make_realtime_channel(const LinkConfig& config, Direction which) {
  return RealtimeChannel<Msg>(make_direction(config, which), config.seed, which, config.realtime,
                              config.sample_time_s);
}

/// Delays around the control loop (docs/architecture.md section 4): the cable part is uplink + downlink (66 km at
/// 0.66c each way: 8 samples at 12 kHz); the loop the controller must tolerate adds one sample of
/// computation. Deterministic parts only (nominal, and the Dbar of time-varying profiles), jitter
/// excluded. Steps round each direction on its own, as the lockstep channels do.
struct LoopDelay {
  double link_nominal_s = 0.0;  // nominal uplink + nominal downlink
  double link_max_s = 0.0;      // max D uplink + max D downlink
  long long link_nominal_steps = 0;
  long long link_max_steps = 0;
  long long loop_steps = 0;      // link_nominal_steps + 1
  long long loop_max_steps = 0;  // link_max_steps + 1
};
LoopDelay loop_delay(const LinkConfig& config);

}  // namespace amb::link
