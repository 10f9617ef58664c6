#pragma once
// The rig's per-sample body, apart from its lifecycle (rig_app.hpp): what amb-rig does at each sampling
// instant, as functions a test drives in-process with real DDS endpoints and an allocation counter
// (tests/loops/rig_loop_test.cpp). Every method is REAL-TIME SAFE: it measures, converts
// (core/dds/convert.hpp), writes best-effort (realtime) samples, appends to the log batcher (whose ring
// hands batches to a writer thread), steps the plant, and hands its counters to the housekeeping thread
// through a wait-free box. Nothing here allocates, locks, throws or formats a log line.
//
// lockstep, step k:  publish_sample(k); take_command_for(k) until kHave (the caller waits on the reader
//                    in between: lockstep waits for its command by design); apply_and_step(k).
// realtime, step k:  the caller sleeps to the step's deadline, then realtime_step(k, deadline): every
//                    command that arrived goes into the playout buffer at the step it is designed for (its
//                    apply_step = from_step + the design loop delay, stamped by the shore); the command of
//                    step k is applied if it is there; else the forecast that came with the newest
//                    command whose step has passed ([realtime] forecast_steps: the shore's prediction of
//                    the commands after it) gives step k's, while it lasts; else the last one is held
//                    (zero-order hold); then the sample, the log, the plant step. Host jitter below the
//                    jitter budget thus becomes the constant loop delay the controller was designed for,
//                    and a stall of the host or the cable up to the forecast's length plays the
//                    controller's own prediction instead of one frozen command.
// Both modes: the shore's command of the step goes through the safety supervisor
// (core/safety/rig_supervisor.hpp: watchdog, local fallback, handover) before it reaches the plant, and
// only commands whose every voltage is finite and in range count (the others are counted and dropped).
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/control_writer.hpp"
#include "core/dds/convert.hpp"
#include "core/dds/log_batcher.hpp"
#include "core/dds/participant.hpp"
#include "core/experiment/experiment.hpp"
#include "core/link/lockstep_link.hpp"
#include "core/plant/plant.hpp"
#include "core/safety/rig_supervisor.hpp"
#include "core/util/latency_histogram.hpp"
#include "core/util/triple_buffer.hpp"

namespace amb::rig {

/// What the loop counts; the housekeeping thread publishes it as RigStatus at 10 Hz.
struct RigCounters {
  std::int64_t step = 0;                // steps done
  std::uint64_t late_steps = 0;         // realtime: steps that began more than a period after their deadline
  std::uint64_t missing_commands = 0;   // realtime: steps from the loop delay on whose command was not there
  std::uint64_t on_time_steps = 0;      // realtime: steps that applied the command designed for them
  std::uint64_t late_commands = 0;      // realtime: commands that arrived after the step they were for
  std::uint64_t rejected_commands = 0;  // realtime: apply_step not after from_step, or beyond the buffer
  std::uint64_t held_commands = 0;  // lockstep: steps holding the last command (the link lost the new one)
  std::uint64_t invalid_commands = 0;  // a NaN, Inf or out-of-range voltage: never applied, never fresh
  std::uint64_t forecast_steps = 0;    // realtime: steps whose command was not there, played from a forecast
  std::uint32_t touchdown_events = 0;
  double max_step_compute_s = 0.0;  // the plant step alone
  safety::SupervisorCounters safety;  // watchdog trips, handovers, steps on the fallback
  std::uint32_t rig_mode = 0;         // amb::msg::kRigMode* of the last step
  std::uint32_t landing_phase = 0;    // amb::msg::kLandingPhase*
  std::uint32_t landing_reason = 0;   // amb::msg::kLandingReason*
  double landing_peak_contact_force_N = 0.0;  // during the landing (beam: N m)
  std::uint32_t landing_contacts = 0;         // touchdowns during the landing
};

/// kBackendFault: the hardware backend reported a fault (plant::BackendHealth::fault): the rig's safe state.
enum class RigStep { kOk, kPlantFailed, kBackendFault };

class RigLoop {
 public:
  using SensorWriter = dds::ControlWriter<amb::msg::SensorSamplePubSubType>;
  using CommandReader = dds::Reader<amb::msg::ActuatorCommandPubSubType>;
  using Log = dds::LogBatcher<amb::msg::RigLogBatch>;

  /// Not real-time safe (configure step). Every reference must outlive the loop.
  RigLoop(const experiment::Experiment& e, plant::PlantBackend& plant, SensorWriter& sensor,
          CommandReader& commands, Log& log);

  // Lockstep.
  /// Measures step k and publishes its sample (stamped k Ts). False if the write failed.
  bool publish_sample(std::int64_t k) noexcept;
  enum class Take { kHave, kNotYet, kOutOfOrder };
  /// Takes arrived commands (each is logged) until the one the link stamped apply_step = k.
  /// kOutOfOrder: a command for a later step came first (out_of_order_step() says which).
  Take take_command_for(std::int64_t k) noexcept;
  /// Logs the sample and the truth, applies the command taken for step k and steps the plant.
  RigStep apply_and_step(std::int64_t k) noexcept;

  // Realtime.
  /// One whole step k whose deadline (CLOCK_MONOTONIC ns) has come.
  RigStep realtime_step(std::int64_t k, std::int64_t deadline_ns) noexcept;
  // The landing (core/safety/rig_supervisor.hpp), after the experiment's last step or after a stop:
  /// Asks the supervisor to land from the next step on.
  void request_landing(safety::LandingReason why) noexcept { sup_.request_landing(why); }
  /// One step k of a landing after the experiment (no sample is published: the run is over; arriving
  /// commands are taken and logged). Returns kOk also once landed (landed() says so).
  RigStep landing_step(std::int64_t k) noexcept;
  bool landed() const noexcept { return sup_.landed(); }
  bool landing() const noexcept { return sup_.landing(); }

  /// Takes and logs whatever commands arrive after the last step (the answers to the last samples).
  /// Returns how many were taken.
  int take_trailing_commands() noexcept;

  /// Hands the loop's timing histograms to the housekeeping thread (the loop does it every 100 ms; the
  /// app once more at the end). REAL-TIME SAFE.
  void publish_timing() noexcept { timing_box_.write(timing_); }
  TripleBuffer<LoopTimingHistograms>& timing_box() noexcept { return timing_box_; }
  /// The loop's own histograms (the loop's thread only).
  const LoopTimingHistograms& timing() const noexcept { return timing_; }

  const RigCounters& counters() const noexcept { return counters_; }
  /// The shore's command of the last step, as it went to the supervisor: the one designed for it, a
  /// forecast entry (forecast_index > 0), or the last one held.
  const link::RigCommand& shore_command() const noexcept { return rc_; }
  const safety::RigSupervisor& supervisor() const noexcept { return sup_; }
  /// The counters as the loop last published them, for another thread.
  TripleBuffer<RigCounters>& counters_box() noexcept { return box_; }
  std::uint64_t out_of_order_step() const noexcept { return out_of_order_step_; }

 private:
  void log_command(std::int64_t now_ns) noexcept;
  /// cm_ into incoming_ and its forecast into incoming_forecast_; false (counted) when a voltage of
  /// either is not finite or out of range.
  bool accept_command() noexcept;
  /// Step k has no command of its own: its entry of forecast_, if that covers k, becomes rc_.
  void play_forecast(std::int64_t k) noexcept;

  const experiment::Experiment& e_;
  plant::PlantBackend& plant_;
  SensorWriter& sensor_;
  CommandReader& commands_;
  Log& log_;
  plant::Measurement m_;
  plant::Truth truth_;
  link::RigCommand rc_;        // the shore's command of this step (the last valid one held)
  link::RigCommand incoming_;  // a command just taken
  safety::RigSupervisor sup_;
  dds::RigHeld held_;          // what acted over the last interval: reported in the next sample
  amb::msg::SensorSample sm_;
  amb::msg::ActuatorCommand cm_;
  amb::msg::RigTruth tm_;
  RigCounters counters_;
  TripleBuffer<RigCounters> box_;
  std::uint64_t out_of_order_step_ = 0;
  std::int64_t period_ns_ = 0;
  // realtime
  /// The forecast one command carried: values[i * channels + c] is channel c of the command the shore
  /// expected to send for step apply_step + 1 + i.
  struct Forecast {
    std::int64_t from_step = -1, apply_step = -1;
    int steps = 0;
    std::size_t count = 0;    // values in use: steps times the command's channels
    std::uint32_t flags = 0;  // the command's own (kCommandSynchronized stays with its forecast)
    std::array<double, kMaxForecastValues> values{};
    /// f's header and the values in use, not the rest of the array (none when commands carry no forecast).
    void assign(const Forecast& f) noexcept {
      from_step = f.from_step;
      apply_step = f.apply_step;
      steps = f.steps;
      count = f.count;
      flags = f.flags;
      std::copy_n(f.values.begin(), f.count, values.begin());
    }
  };
  struct PlayoutSlot {
    std::int64_t apply_step = -1;  // the step this slot's command is for (-1: empty)
    link::RigCommand command;
    Forecast forecast;
  };
  std::vector<PlayoutSlot> playout_;  // experiment::kMaxPlayoutSteps slots, made by the constructor
  Forecast incoming_forecast_;        // the forecast of the command just taken
  Forecast forecast_;                 // that of the newest command whose step has come (applied or late)
  std::int64_t newest_from_ = -1;  // the newest from_step of a valid command received (-1: none)
  int newest_forecast_steps_ = 0;  // the forecast that newest command carries
  std::int64_t wake_late_ns_ = 0;
  bool realtime_ = false;
  LoopTimingHistograms timing_;
  TripleBuffer<LoopTimingHistograms> timing_box_;
  std::int64_t next_timing_ns_ = 0;
  std::uint32_t touchdowns_before_landing_ = 0;
};

}  // namespace amb::rig
