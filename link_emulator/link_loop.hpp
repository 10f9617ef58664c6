#pragma once
// The link's per-sample body, apart from its lifecycle (link_app.hpp): what amb-link does with each sample
// and command, as functions a test drives in-process with real DDS endpoints and an allocation counter
// (tests/loops/link_loop_test.cpp). REAL-TIME SAFE throughout: no allocation, lock, exception or log line.
// Statistics leave the loop as snapshots through a wait-free box every 100 ms; the housekeeping thread
// publishes them (LinkStats, a reliable write) apart from the sample path.
//
// lockstep:  lockstep_serve() after each wait on the WaitSet: link::LockstepLink (the same code as
//            amb-sim) decides each hop, one command per rig step goes out as soon as the step is resolved.
// realtime:  realtime_iteration(), one pass of the loop described at its definition (link_loop.cpp).
#include <array>
#include <cstdint>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <memory>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/control_writer.hpp"
#include "core/dds/log_batcher.hpp"
#include "core/dds/participant.hpp"
#include "core/experiment/experiment.hpp"
#include "core/link/link.hpp"
#include "core/link/lockstep_link.hpp"
#include "core/link/wake_pacer.hpp"
#include "core/util/triple_buffer.hpp"
#include "link_emulator/realtime_pacing.hpp"

namespace amb::linkemu {

/// Both directions' statistics as the loop last snapshot them (index 0 uplink, 1 downlink).
struct LinkSnapshot {
  std::array<link::StatsSnapshot, 2> direction{};
  std::array<double, 2> configured_delay_s{};
  std::uint64_t seq = 0;  // counts snapshots
};

/// What the realtime loop's pacing did (reported at the end of a run).
struct PacingCounters {
  std::uint64_t waits = 0, data_wakes = 0, spins = 0, released = 0;
};

class LinkLoop {
 public:
  using SensorReader = dds::Reader<amb::msg::SensorSamplePubSubType>;
  using SensorWriter = dds::ControlWriter<amb::msg::SensorSamplePubSubType>;
  using CommandReader = dds::Reader<amb::msg::ActuatorCommandPubSubType>;
  using CommandWriter = dds::ControlWriter<amb::msg::ActuatorCommandPubSubType>;
  using Log = dds::LogBatcher<amb::msg::LinkSampleBatch>;

  /// Not real-time safe (configure step: builds the channels and the wait set).
  LinkLoop(const experiment::Experiment& e, SensorReader& sensor_in, SensorWriter& sensor_out,
           CommandReader& command_in, CommandWriter& command_out, Log& log);
  ~LinkLoop();
  LinkLoop(const LinkLoop&) = delete;
  LinkLoop& operator=(const LinkLoop&) = delete;

  // Lockstep.
  /// Waits on both readers up to `timeout_ns`, then forwards and resolves whatever arrived.
  void lockstep_serve(std::int64_t timeout_ns) noexcept;
  /// Every rig step resolved and every command the shore computed accounted for.
  bool lockstep_done() const noexcept;
  std::int64_t resolved_steps() const noexcept { return resolved_; }

  // Realtime.
  /// Starts the channels' clocks (call once, right before the first iteration).
  void realtime_start(std::int64_t epoch_ns) noexcept;
  /// One pass of the realtime loop. Returns false once the run is over (the final sample went through and
  /// the line has been empty for 200 ms).
  bool realtime_iteration() noexcept;
  /// The events still held back, into the log (end of the run).
  void flush_events() noexcept;
  const PacingCounters& pacing() const noexcept { return pacing_; }
  const link::WakePacer& pacer() const noexcept { return pacer_; }
  std::int64_t hop_compensation_ns(int direction) const noexcept;
  std::int64_t hop_reception_ns(int direction) const noexcept;
  bool compensates() const noexcept { return compensate_; }

  /// Takes a snapshot of both directions' statistics into the box (the window restarts). The loops call it
  /// every 100 ms; the app once more at the end.
  void snapshot_stats() noexcept;
  TripleBuffer<LinkSnapshot>& stats_box() noexcept { return stats_box_; }

 private:
  void log_event(std::uint32_t direction, std::uint64_t step, const link::HopFate& fate) noexcept;
  void flush_resolved() noexcept;
  void add_event(std::uint32_t direction, std::uint64_t step, std::int64_t delay_ns, bool duplicate) noexcept;

  const experiment::Experiment& e_;
  SensorReader& sensor_in_;
  SensorWriter& sensor_out_;
  CommandReader& command_in_;
  CommandWriter& command_out_;
  Log& log_;
  eprosima::fastdds::dds::WaitSet ws_;
  eprosima::fastdds::dds::ConditionSeq active_;
  amb::msg::SensorSample sm_;
  amb::msg::ActuatorCommand cm_, out_;
  amb::msg::LinkSampleEvent event_;
  std::int64_t stats_every_ = 1;
  std::int64_t next_stats_ns_ = 0;
  TripleBuffer<LinkSnapshot> stats_box_;
  LinkSnapshot snapshot_;
  // lockstep
  std::unique_ptr<link::LockstepLink> lockstep_;
  link::RigCommand rc_;
  std::int64_t resolved_ = 0, last_forwarded_ = -1, last_command_ = -1;
  bool final_seen_ = false;
  // realtime
  std::unique_ptr<link::RealtimeChannel<amb::msg::SensorSample>> rt_up_;
  std::unique_ptr<link::RealtimeChannel<amb::msg::ActuatorCommand>> rt_dn_;
  link::Released<amb::msg::SensorSample> rs_;
  link::Released<amb::msg::ActuatorCommand> rcmd_;
  struct PendingEvent {  // a LinkSampleEvent waiting until the releases due at the same time are out
    std::uint32_t direction = 0;
    std::uint64_t step = 0;
    std::int64_t delay_ns = 0;
    bool duplicate = false;
  };
  std::array<PendingEvent, 64> pending_{};
  std::size_t n_pending_ = 0;
  bool compensate_ = false;
  HopLatencyEstimator hop_rx_[2], hop_app_[2];
  link::WakePacer pacer_;
  PacingCounters pacing_;
  bool final_sensor_released_ = false;
  std::int64_t quiet_since_ = 0;
};

}  // namespace amb::linkemu
