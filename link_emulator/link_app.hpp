#pragma once
// amb-link: the cable. The only participant in both domains: it reads sensor samples in the subsea
// domain and releases them in the shore domain after the uplink delay, and carries commands back the
// other way. What each sample experienced goes to the monitor as LinkSampleEvents packed in LinkSampleBatch
// messages (dds::LogBatcher), with LinkStats at 10 Hz.
//
// lockstep:  sim::LockstepLink (the same code as amb-sim): whole-sample delays, one command per rig step.
// realtime:  link::RealtimeChannel per direction: release at absolute deadlines on CLOCK_MONOTONIC, one
//            loop for both that blocks on the readers' WaitSet until shortly before the next release and
//            spins only the last few microseconds (link::WakePacer); see run_realtime().
#include <memory>
#include <string>

#include "core/dds/app.hpp"
#include "core/dds/log_path.hpp"
#include "core/link/link.hpp"
#include "core/sim/experiment.hpp"
#include "core/sim/lockstep_link.hpp"

namespace amb::linkemu {

class LinkApp {
 public:
  LinkApp(const sim::Experiment& e, const std::string& partition);
  int run();

 private:
  int run_lockstep();
  int run_realtime();
  void publish_stats(bool final);
  /// Appends the event to the log batch (written by log_->batcher().flush_due()). REAL-TIME SAFE.
  void log_event(std::uint32_t direction, std::uint64_t step, std::int64_t delay_ns, bool dropped,
                 bool duplicated);

  const sim::Experiment& e_;
  std::unique_ptr<dds::Participant> subsea_, shore_;
  std::unique_ptr<dds::Reader<amb::msg::SensorSamplePubSubType>> sensor_in_;
  std::unique_ptr<dds::Writer<amb::msg::SensorSamplePubSubType>> sensor_out_;
  std::unique_ptr<dds::Reader<amb::msg::ActuatorCommandPubSubType>> command_in_;
  std::unique_ptr<dds::Writer<amb::msg::ActuatorCommandPubSubType>> command_out_;
  std::unique_ptr<dds::LogPath<amb::msg::LinkSampleBatchPubSubType>> log_;  // writer, thread, batcher
  std::unique_ptr<dds::Writer<amb::msg::LinkStatsPubSubType>> stats_;
  std::unique_ptr<dds::ProcessAnnouncer> announcer_;
  std::unique_ptr<dds::ControlListener> control_;
  std::unique_ptr<sim::LockstepLink> lockstep_;
  std::unique_ptr<link::RealtimeChannel<amb::msg::SensorSample>> rt_up_;
  std::unique_ptr<link::RealtimeChannel<amb::msg::ActuatorCommand>> rt_dn_;
  amb::msg::LinkSampleEvent event_msg_;
  std::string dds_threads_scheduling_ = "unchanged";
};

}  // namespace amb::linkemu
