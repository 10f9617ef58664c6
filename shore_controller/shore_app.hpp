#pragma once
// amb-shore: hosts the controller. One update per received sensor sample; the command goes back
// through the cable. The predictor horizon (the controller's loop_delay_steps) comes from the
// configuration; it is checked against what the link announces in its statistics. What it took and what it
// sent go to the monitor in batches (ShoreLogBatch, dds::LogBatcher).
#include <array>
#include <memory>

#include "core/control/controller.hpp"
#include "core/dds/app.hpp"
#include "core/dds/log_path.hpp"
#include "core/sim/experiment.hpp"

namespace amb::shore {

class ShoreApp {
 public:
  ShoreApp(const sim::Experiment& e, const std::string& partition);
  int run();

 private:
  void publish_status();

  const sim::Experiment& e_;
  std::unique_ptr<plant::PlantBackend> info_source_;
  std::unique_ptr<control::Controller> controller_;
  std::unique_ptr<dds::Participant> dp_;
  std::unique_ptr<dds::Reader<amb::msg::SensorSamplePubSubType>> sensor_;
  std::unique_ptr<dds::Writer<amb::msg::ActuatorCommandPubSubType>> command_;
  std::unique_ptr<dds::Writer<amb::msg::ControllerStatusPubSubType>> status_;
  std::unique_ptr<dds::LogPath<amb::msg::ShoreLogBatchPubSubType>> log_;  // writer, publisher thread, batcher
  std::unique_ptr<dds::Reader<amb::msg::LinkStatsPubSubType>> link_stats_;
  std::unique_ptr<dds::ProcessAnnouncer> announcer_;
  std::unique_ptr<dds::ControlListener> control_;
  amb::msg::ControllerStatus status_msg_;
  std::array<double, 1024> recent_update_s_{};
  std::array<double, 1024> scratch_{};
  std::size_t recent_count_ = 0;
  bool delay_warned_ = false;
  double link_delay_s_[2] = {-1.0, -1.0};  // latest configured uplink / downlink delay from LinkStats
};

}  // namespace amb::shore
