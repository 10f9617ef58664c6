#pragma once
// amb-shore: hosts the controller. One update per received sensor sample; the command goes back
// through the cable (ShoreLoop, shore_loop.hpp, the per-sample body). The predictor horizon (the
// controller's loop_delay_steps) comes from the configuration; the housekeeping thread checks it against
// what the link announces in its statistics, and publishes ControllerStatus at 10 Hz. What the loop took
// and what it sent go to the monitor in batches (ShoreLogBatch, dds::LogBatcher).
#include <chrono>
#include <memory>

#include "core/control/controller.hpp"
#include "core/dds/housekeeping.hpp"
#include "core/dds/log_path.hpp"
#include "core/dds/process_lifecycle.hpp"
#include "core/experiment/experiment.hpp"
#include "shore_controller/shore_loop.hpp"

namespace amb::shore {

class ShoreApp {
 public:
  ShoreApp(const experiment::Experiment& e, const std::string& partition);
  int run();

 private:
  /// Housekeeping: ControllerStatus from the loop's counters, the link's delay against the design.
  void housekeeping();

  const experiment::Experiment& e_;
  std::unique_ptr<control::Controller> controller_;
  std::unique_ptr<dds::Participant> dp_;
  std::unique_ptr<dds::Reader<amb::msg::SensorSamplePubSubType>> sensor_;
  std::unique_ptr<dds::ControlWriter<amb::msg::ActuatorCommandPubSubType>> command_;
  std::unique_ptr<dds::Writer<amb::msg::ControllerStatusPubSubType>> status_;
  std::unique_ptr<dds::LogPath<amb::msg::ShoreLogBatchPubSubType>> log_;  // writer, publisher thread, batcher
  std::unique_ptr<dds::Reader<amb::msg::LinkStatsPubSubType>> link_stats_;
  std::unique_ptr<dds::ProcessLifecycle> life_;
  std::unique_ptr<ShoreLoop> loop_;
  // Housekeeping thread only.
  amb::msg::ControllerStatus status_msg_;
  bool delay_warned_ = false;
  std::uint64_t failed_writes_reported_ = 0;
  double link_delay_s_[2] = {-1.0, -1.0};  // latest configured uplink / downlink delay from LinkStats
  std::uint64_t departures_reported_ = 0;
  std::chrono::steady_clock::time_point departure_warned_at_{};
  std::unique_ptr<LoopTimingHistograms> timing_ = std::make_unique<LoopTimingHistograms>();  // its copy
};

}  // namespace amb::shore
