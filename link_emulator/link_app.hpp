#pragma once
// amb-link: the cable. The only participant in both domains: it reads sensor samples in the subsea
// domain and releases them in the shore domain after the uplink delay, and carries commands back the
// other way. What each sample experienced goes to the monitor as LinkSampleEvents packed in LinkSampleBatch
// messages (dds::LogBatcher). The per-sample body is LinkLoop (link_loop.hpp); this is its lifecycle and
// the 10 Hz housekeeping thread (LinkStats from the loop's snapshots, experiment control) beside it.
//
// lockstep:  link::LockstepLink (the same code as amb-sim): whole-sample delays, one command per rig step.
// realtime:  link::RealtimeChannel per direction: each sample is taken and scheduled in a listener on
//            Fast DDS's receive thread, which then releases what is due in both directions (the arrivals
//            carry the releases); one backstop thread releases what no arrival carried, and at slow
//            rates sleeps to each release at its absolute deadline on CLOCK_MONOTONIC (link_loop.hpp).
#include <memory>
#include <string>

#include "core/dds/housekeeping.hpp"
#include "core/dds/log_path.hpp"
#include "core/dds/process_lifecycle.hpp"
#include "core/experiment/experiment.hpp"
#include "link_emulator/link_loop.hpp"

namespace amb::linkemu {

class LinkApp {
 public:
  LinkApp(const experiment::Experiment& e, const std::string& partition);
  int run();

 private:
  int run_lockstep();
  int run_realtime();
  /// Publishes the loop's latest statistics snapshot (housekeeping; `final`: the run's figures).
  void publish_stats(bool final);

  const experiment::Experiment& e_;
  std::unique_ptr<dds::Participant> subsea_, shore_;
  std::unique_ptr<dds::Reader<amb::msg::SensorSamplePubSubType>> sensor_in_;
  std::unique_ptr<dds::ControlWriter<amb::msg::SensorSamplePubSubType>> sensor_out_;
  std::unique_ptr<dds::Reader<amb::msg::ActuatorCommandPubSubType>> command_in_;
  std::unique_ptr<dds::ControlWriter<amb::msg::ActuatorCommandPubSubType>> command_out_;
  std::unique_ptr<dds::LogPath<amb::msg::LinkSampleBatchPubSubType>> log_;  // writer, thread, batcher
  std::unique_ptr<dds::Writer<amb::msg::LinkStatsPubSubType>> stats_;
  std::unique_ptr<dds::ProcessLifecycle> life_;
  std::unique_ptr<LinkLoop> loop_;
  std::string dds_threads_scheduling_ = "unchanged";
  bool placed_ = false;              // [run.placement.link] given: it decides CPUs and priorities
  std::uint64_t published_seq_ = 0;  // housekeeping thread only
};

}  // namespace amb::linkemu
