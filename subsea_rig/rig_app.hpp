#pragma once
// amb-rig: owns the plant (simulated or hardware, behind plant::PlantBackend), publishes one
// SensorSample per sampling instant, applies commands under zero-order hold, and publishes for the monitor
// its status and, batched (RigLogBatch, dds::LogBatcher), the samples it sent, the truth and the commands
// it took. The per-sample body is RigLoop (rig_loop.hpp); this is its lifecycle and the 10 Hz housekeeping
// thread (RigStatus, experiment control) beside it.
//
// lockstep:  step k waits for the command the link stamped with apply_step = k (the link emits exactly
//            one per step), so the run is independent of machine load.
// realtime:  steps are paced on CLOCK_MONOTONIC with absolute deadlines; the newest command received
//            before a step is applied (zero-order hold) and late or missing commands are counted.
#include <memory>

#include "core/dds/housekeeping.hpp"
#include "core/dds/log_path.hpp"
#include "core/dds/process_lifecycle.hpp"
#include "core/experiment/experiment.hpp"
#include "subsea_rig/rig_loop.hpp"

namespace amb::rig {

class RigApp {
 public:
  RigApp(const experiment::Experiment& e, const std::string& partition);
  /// Runs the experiment; returns the exit status.
  int run();

 private:
  int run_lockstep();
  int run_realtime();
  /// Housekeeping: the loop's counters as RigStatus (a reliable write, off the sample path).
  void publish_status(std::uint32_t state);
  /// Realtime, after the last step: logs the commands still arriving (the link releases the answers to the
  /// last samples up to a loop delay later) until the line has been quiet for a while.
  void log_trailing_commands();
  /// The landing from step k0 on ([landing]; core/safety/rig_supervisor.hpp), at the sample rate in realtime,
  /// as fast as the plant steps in lockstep, until landed. False if the plant failed or it did not finish.
  bool land(std::int64_t k0, safety::LandingReason why);
  /// A hardware fault at step k (plant::BackendHealth::fault): outputs to zero, the run ends (exit 1).
  int safe_stop(std::int64_t k);
  /// Hardware backends: the link's counters and the exchange time, logged at the end of the run.
  void report_hardware();

  const experiment::Experiment& e_;
  std::unique_ptr<plant::PlantBackend> plant_;
  std::unique_ptr<dds::Participant> dp_;
  std::unique_ptr<dds::ControlWriter<amb::msg::SensorSamplePubSubType>> sensor_;
  std::unique_ptr<dds::LogPath<amb::msg::RigLogBatchPubSubType>> log_;  // writer, publisher thread, batcher
  std::unique_ptr<dds::Writer<amb::msg::RigStatusPubSubType>> status_;
  std::unique_ptr<dds::Reader<amb::msg::ActuatorCommandPubSubType>> command_;
  std::unique_ptr<dds::ProcessLifecycle> life_;
  std::unique_ptr<RigLoop> loop_;
  amb::msg::RigStatus status_msg_;  // housekeeping thread only
  bool said_waiting_ = false;       // housekeeping thread only: "waiting for the monitor" said
  std::unique_ptr<LoopTimingHistograms> timing_ = std::make_unique<LoopTimingHistograms>();  // its copy
};

}  // namespace amb::rig
