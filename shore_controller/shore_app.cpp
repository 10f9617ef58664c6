#include "shore_controller/shore_app.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "core/sim/msg_convert.hpp"

namespace amb::shore {

ShoreApp::ShoreApp(const sim::Experiment& e, const std::string& partition) : e_(e) {
  // The controller needs the rig's channel layout and limits (not its state): take them from the
  // rig description through a configured but unused backend.
  info_source_ = sim::make_plant(e_);
  controller_ = sim::make_controller(e_, info_source_->info());
  dds::ParticipantOptions o;
  o.domain = e_.dds.shore_domain;
  o.qos_file = e_.dds.qos_file;
  o.name = "amb-shore";
  o.partition = partition.empty() ? e_.dds.partition : partition;
  o.initial_peers = e_.dds.initial_peers;
  o.discovery_server = e_.dds.discovery_server;
  dp_ = std::make_unique<dds::Participant>(o);
  const std::string control = dds::control_profile(e_.mode);
  sensor_ = std::make_unique<dds::Reader<amb::msg::SensorSamplePubSubType>>(*dp_, dds::kSensorTopic, control);
  command_ =
      std::make_unique<dds::Writer<amb::msg::ActuatorCommandPubSubType>>(*dp_, dds::kCommandTopic, control);
  status_ = std::make_unique<dds::Writer<amb::msg::ControllerStatusPubSubType>>(
      *dp_, dds::kControllerStatusTopic, "log");
  link_stats_ =
      std::make_unique<dds::Reader<amb::msg::LinkStatsPubSubType>>(*dp_, dds::kLinkStatsTopic, "log");
  log_ = std::make_unique<dds::LogPath<amb::msg::ShoreLogBatchPubSubType>>(*dp_, dds::kShoreLogTopic,
                                                                           e_.rig_id, e_.mode);
  announcer_ = std::make_unique<dds::ProcessAnnouncer>("shore", e_.rig_id, *dp_);
  control_ = std::make_unique<dds::ControlListener>(*dp_, e_.rig_id);
  status_msg_.rig_id(e_.rig_id);
  status_msg_.loop_delay_steps(static_cast<std::uint32_t>(controller_->loop_delay_steps()));
}

void ShoreApp::publish_status() {
  const std::size_t n = std::min(recent_count_, recent_update_s_.size());
  if (n > 0) {
    std::copy(recent_update_s_.begin(), recent_update_s_.begin() + static_cast<std::ptrdiff_t>(n),
              scratch_.begin());
    std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(n / 2),
                     scratch_.begin() + static_cast<std::ptrdiff_t>(n));
    status_msg_.median_update_s(scratch_[n / 2]);
  }
  status_->write(status_msg_);
  // Check the predictor horizon against what the cable really does.
  amb::msg::LinkStats ls;
  while (link_stats_->take(ls)) {
    if (ls.direction() < 2) link_delay_s_[ls.direction()] = ls.configured_delay_s();
  }
  if (link_delay_s_[0] >= 0.0 && link_delay_s_[1] >= 0.0 && !delay_warned_) {
    const double link_steps = (link_delay_s_[0] + link_delay_s_[1]) / e_.sample_time_s + 1.0;
    if (std::abs(link_steps - controller_->loop_delay_steps()) > 0.5) {
      spdlog::warn(
          "amb-shore: the controller was designed for a loop delay of {} samples; the link reports {:.2f}",
          controller_->loop_delay_steps(), link_steps);
      delay_warned_ = true;
    }
  }
}

int ShoreApp::run() {
  announcer_->announce(amb::msg::kStateStarting);
  const auto timeout = std::chrono::seconds(30);
  // The link writes our samples and reads our commands; the monitor reads our log batches.
  if (!sensor_->wait_matched(1, timeout) || !command_->wait_matched(1, timeout) ||
      !log_->writer().wait_matched(1, timeout)) {
    spdlog::error("amb-shore: discovery timed out (sensor writers {}, command readers {}, log readers {})",
                  sensor_->matched(), command_->matched(), log_->writer().matched());
    announcer_->announce(amb::msg::kStateFailed, 0, "discovery timed out");
    return 1;
  }
  controller_->activate();
  announcer_->announce(amb::msg::kStateReady);
  spdlog::info("amb-shore: controller {} designed for a loop delay of {} samples ({:.4g} ms)",
               controller_->name(), controller_->loop_delay_steps(),
               1e3 * controller_->loop_delay_steps() * e_.sample_time_s);
  if (!control_->wait_start(std::chrono::seconds(60))) {
    announcer_->announce(amb::msg::kStateFailed, 0, "no start");
    return 1;
  }
  announcer_->announce(amb::msg::kStateRunning);
  amb::msg::SensorSample sm;
  amb::msg::ActuatorCommand cm;
  control::ControllerInput in;
  control::ControllerOutput out;
  const bool lockstep = e_.mode == "lockstep";
  const std::int64_t status_every = std::max<std::int64_t>(1, std::llround(0.1 / e_.sample_time_s));
  std::uint64_t updates = 0, rejected = 0, saturated = 0;
  double max_update_s = 0.0;
  bool final_seen = false;
  while (!dds::stop_requested().load() && !final_seen) {
    sensor_->wait(std::chrono::milliseconds(100));
    control_->poll();
    log_->batcher().flush_due(dds::monotonic_ns());
    while (sensor_->take(sm)) {
      if (sm.rig_id() != e_.rig_id) continue;
      in.step = static_cast<std::int64_t>(sm.step());
      const std::size_t n = std::min<std::size_t>(sm.channel_count(), kMaxChannels);
      in.sensor_V.size = static_cast<std::size_t>(controller_->input_size());
      const double r = sim::reference_V(e_, info_source_->info(), in.step);
      for (std::size_t i = 0; i < in.sensor_V.size; ++i)
        in.sensor_V[i] = i < n ? sm.sensor_V()[i] - r : kNoValue;
      in.speed_rad_s = sm.speed_rad_s();
      in.rotor_angle_rad = sm.rotor_angle_rad();
      const std::int64_t t0 = dds::monotonic_ns();
      controller_->update(in, out);
      const double dt = 1e-9 * static_cast<double>(dds::monotonic_ns() - t0);
      max_update_s = std::max(max_update_s, dt);
      recent_update_s_[recent_count_++ % recent_update_s_.size()] = dt;
      ++updates;
      if (out.input_rejected) ++rejected;
      if (out.saturated) ++saturated;
      cm.rig_id(e_.rig_id);
      cm.from_step(sm.step());
      cm.apply_step(0);
      cm.stamp_ns(lockstep ? sm.stamp_ns() : dds::monotonic_ns());
      cm.channel_count(static_cast<std::uint32_t>(out.command_V.size));
      for (std::size_t i = 0; i < kMaxChannels; ++i)
        cm.command_V()[i] = i < out.command_V.size ? out.command_V[i] : 0.0;
      cm.controller_mode(0);
      cm.status_flags(out.saturated ? amb::msg::kCommandSaturated : 0u);
      cm.link_delay_ns(0);
      cm.link_release_ns(0);
      const bool sent = command_->write(cm);
      // The log after the command has gone: what was taken and what was sent, then a due batch.
      const std::int64_t now = dds::monotonic_ns();
      log_->batcher().append<0>(now, [&](amb::msg::ShoreLogBatch& b, std::size_t i) { b.sensor()[i] = sm; });
      if (sent) {
        log_->batcher().append<1>(now,
                                  [&](amb::msg::ShoreLogBatch& b, std::size_t i) { b.command()[i] = cm; });
      } else {
        spdlog::warn("amb-shore: command write failed for step {}", sm.step());
      }
      log_->batcher().flush_due(now);
      if ((sm.status_flags() & amb::msg::kSensorFinal) != 0) final_seen = true;
      if (static_cast<std::int64_t>(sm.step()) % status_every == 0) {
        status_msg_.step(sm.step());
        status_msg_.updates(updates);
        status_msg_.rejected_samples(rejected);
        status_msg_.saturated_updates(saturated);
        status_msg_.max_update_s(max_update_s);
        publish_status();
      }
    }
  }
  status_msg_.updates(updates);
  status_msg_.rejected_samples(rejected);
  status_msg_.saturated_updates(saturated);
  status_msg_.max_update_s(max_update_s);
  publish_status();
  // The partial last batch; the monitor acknowledges every batch before we say we are done.
  log_->finish("amb-shore");
  command_->wait_acknowledged(std::chrono::seconds(10));
  status_->wait_acknowledged(std::chrono::seconds(5));
  log_->writer().wait_acknowledged(std::chrono::seconds(30));
  controller_->deactivate();
  spdlog::info("amb-shore: {} updates, {} rejected samples, {} saturated, worst update {:.3g} us", updates,
               rejected, saturated, 1e6 * max_update_s);
  announcer_->announce(amb::msg::kStateDone, status_msg_.step());
  while (!dds::stop_requested().load()) {
    control_->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return 0;
}

}  // namespace amb::shore
