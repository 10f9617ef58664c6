#pragma once
// amb-monitor: joins both domains, takes the producers' log batches (RigLogBatch from the rig,
// ShoreLogBatch from the shore, LinkSampleBatch from the link) and the low-rate status topics, and logs
// every stream to HDF5 (monitor::SampleLogWriter: chunked,
// bounded memory, flushed every second and on SIGINT/SIGTERM), prints a status line every second, and
// at the end writes the run folder (summary.json, plots, report.md) from the log it wrote — the same
// code path as `amb-monitor --replay LOG.h5`.
#include <memory>

#include "core/dds/app.hpp"
#include "core/dds/process_lifecycle.hpp"
#include "core/dds/log_batcher.hpp"
#include "core/monitor/live_status.hpp"
#include "core/monitor/sample_log.hpp"
#include "core/experiment/experiment.hpp"

namespace amb::monitorapp {

class MonitorApp {
 public:
  /// `resumed` > 0: the Nth restart of this run's monitor (its predecessor died mid-run): the log that one
  /// left is kept as log.partN.h5 and this one logs on from whatever arrives, the gap an event.
  MonitorApp(const experiment::Experiment& e, const std::string& partition, const std::string& out_dir,
             int resumed = 0);
  int run();

 private:
  bool drain();  // takes everything available; true if anything was taken
  void unpack(const amb::msg::RigLogBatch& b);
  void note_resumed(const monitor::TruthRecord& first);
  void unpack(const amb::msg::ShoreLogBatch& b);
  void unpack(const amb::msg::LinkSampleBatch& b);

  const experiment::Experiment& e_;
  std::string out_dir_;
  std::unique_ptr<dds::Participant> subsea_, shore_;
  std::unique_ptr<dds::Reader<amb::msg::RigLogBatchPubSubType>> rig_log_;
  std::unique_ptr<dds::Reader<amb::msg::ShoreLogBatchPubSubType>> shore_log_;
  std::unique_ptr<dds::Reader<amb::msg::LinkSampleBatchPubSubType>> link_log_;
  std::unique_ptr<dds::Reader<amb::msg::RigStatusPubSubType>> rig_status_;
  std::unique_ptr<dds::Reader<amb::msg::ControllerStatusPubSubType>> controller_status_;
  std::unique_ptr<dds::Reader<amb::msg::LinkStatsPubSubType>> link_stats_;
  std::unique_ptr<dds::ProcessLifecycle> life_;
  std::unique_ptr<monitor::SampleLogWriter> log_;
  std::unique_ptr<monitor::LiveMetrics> live_;
  std::uint64_t truth_count_ = 0;
  static constexpr std::uint64_t kNotLanding = UINT64_MAX;
  std::uint64_t landing_start_ = kNotLanding;  // the step the rig's landing began
  bool landed_ = false;                        // the landing's last row has arrived
  int resumed_ = 0;                            // restart number (0: the run's first monitor)
  std::string previous_log_;                   // the log the monitor before this one left
  std::uint64_t resumed_at_step_ = UINT64_MAX;  // the first step this monitor logged
  double landing_wall_s_ = 0.0;                // how long the monitor waits for a landing at most
  std::uint64_t sensor_subsea_count_ = 0, command_subsea_count_ = 0, uplink_events_ = 0;
  std::uint64_t sensor_shore_count_ = 0, command_shore_count_ = 0, uplink_dropped_ = 0, downlink_events_ = 0;
  // Batches of each producer by batch_seq: a lost batch is also a gap in the streams it carried.
  dds::BatchSequenceCounter rig_batches_, shore_batches_, link_batches_;
  // One taken batch of each kind (20 kB for the rig's: kept off the stack).
  std::unique_ptr<amb::msg::RigLogBatch> rig_batch_ = std::make_unique<amb::msg::RigLogBatch>();
  std::unique_ptr<amb::msg::ShoreLogBatch> shore_batch_ = std::make_unique<amb::msg::ShoreLogBatch>();
  std::unique_ptr<amb::msg::LinkSampleBatch> link_batch_ = std::make_unique<amb::msg::LinkSampleBatch>();
  double last_link_delay_s_ = 0.0;
  std::vector<std::string> channel_names_;
  std::string displacement_unit_;
};

}  // namespace amb::monitorapp
