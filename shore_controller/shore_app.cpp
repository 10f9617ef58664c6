#include "shore_controller/shore_app.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

#include "core/dds/convert.hpp"
#include "core/dds/placement.hpp"
#include "core/design/controller_factory.hpp"

namespace amb::shore {

ShoreApp::ShoreApp(const experiment::Experiment& e, const std::string& partition) : e_(e) {
  spdlog::info("amb-shore: placement: {}", dds::place_process(e_, "shore"));
  // The controller takes the rig's channel layout and limits from the rig description (no plant here).
  controller_ = control::make_controller(e_);
  dp_ = std::make_unique<dds::Participant>(
      dds::participant_options(e_, e_.dds.shore_domain, "amb-shore", partition));
  const std::string control = dds::control_profile(e_.mode);
  sensor_ = std::make_unique<dds::Reader<amb::msg::SensorSamplePubSubType>>(*dp_, dds::kSensorTopic, control);
  command_ = std::make_unique<dds::ControlWriter<amb::msg::ActuatorCommandPubSubType>>(
      *dp_, dds::kCommandTopic, e_.mode);
  status_ = std::make_unique<dds::Writer<amb::msg::ControllerStatusPubSubType>>(
      *dp_, dds::kControllerStatusTopic, "log");
  link_stats_ =
      std::make_unique<dds::Reader<amb::msg::LinkStatsPubSubType>>(*dp_, dds::kLinkStatsTopic, "log");
  log_ = std::make_unique<dds::LogPath<amb::msg::ShoreLogBatchPubSubType>>(*dp_, dds::kShoreLogTopic,
                                                                           e_.rig_id, e_.mode);
  life_ = std::make_unique<dds::ProcessLifecycle>("shore", e_.rig_id, *dp_);
  loop_ = std::make_unique<ShoreLoop>(e_, *controller_, *sensor_, *command_, log_->batcher());
  status_msg_.rig_id(e_.rig_id);
  status_msg_.loop_delay_steps(static_cast<std::uint32_t>(controller_->loop_delay_steps()));
}

void ShoreApp::housekeeping() {
  ShoreCounters c;
  loop_->counters_box().read(c);
  status_msg_.step(c.step);
  status_msg_.updates(c.updates);
  status_msg_.rejected_samples(c.rejected_samples);
  status_msg_.saturated_updates(c.saturated_updates);
  status_msg_.max_update_s(c.max_update_s);
  status_msg_.median_update_s(loop_->median_update_s());
  status_msg_.measured_loop_delay_steps(c.measured_loop_delay_steps);
  status_msg_.delay_departures(c.delay_departures);
  loop_->timing_box().read(*timing_);
  dds::to_msg(summarize(*timing_), status_msg_.timing());
  status_->write(status_msg_);
  if (c.delay_departures > departures_reported_) {
    // At most once a second: the loop left its design (late commands held at the rig, a link drop).
    const auto now = std::chrono::steady_clock::now();
    if (now - departure_warned_at_ > std::chrono::seconds(1)) {
      spdlog::warn(
          "amb-shore: the loop departed from its design delay of {} samples on {} samples (now {}; {} in "
          "all): the rig held a command because the one designed for its step was late or lost",
          e_.loop_steps, c.delay_departures - departures_reported_, c.measured_loop_delay_steps,
          c.delay_departures);
      departures_reported_ = c.delay_departures;
      departure_warned_at_ = now;
    }
  }
  if (c.failed_command_writes > failed_writes_reported_) {
    spdlog::warn("amb-shore: {} command writes failed (last sample answered: step {})",
                 c.failed_command_writes - failed_writes_reported_, c.step);
    failed_writes_reported_ = c.failed_command_writes;
  }
  // Check the predictor horizon against what the cable really does.
  amb::msg::LinkStats ls;
  while (link_stats_->take(ls)) {
    if (ls.direction() < 2) link_delay_s_[ls.direction()] = ls.configured_delay_s();
  }
  if (link_delay_s_[0] >= 0.0 && link_delay_s_[1] >= 0.0 && !delay_warned_) {
    // The cable's delay plus the computation sample plus the playout buffer's jitter budget (realtime).
    const double link_steps =
        (link_delay_s_[0] + link_delay_s_[1]) / e_.sample_time_s + 1.0 + e_.jitter_budget_steps;
    if (std::abs(link_steps - controller_->loop_delay_steps()) > 0.5) {
      spdlog::warn(
          "amb-shore: the controller was designed for a loop delay of {} samples; the link reports {:.2f}",
          controller_->loop_delay_steps(), link_steps);
      delay_warned_ = true;
    }
  }
}

int ShoreApp::run() {
  // The link writes our samples and reads our commands; the monitor reads our log batches.
  const bool matched = life_->discover(
      [&] { return sensor_->matched() >= 1 && command_->matched() >= 1 && log_->writer().matched() >= 1; },
      [&] {
        return "sensor writers " + std::to_string(sensor_->matched()) + ", command readers " +
               std::to_string(command_->matched()) + ", log readers " +
               std::to_string(log_->writer().matched());
      });
  if (!matched) return 1;
  controller_->activate();
  life_->ready();
  spdlog::info("amb-shore: controller {} designed for a loop delay of {} samples ({:.4g} ms)",
               controller_->name(), controller_->loop_delay_steps(),
               1e3 * controller_->loop_delay_steps() * e_.sample_time_s);
  if (!life_->wait_start()) return 1;
  {
    dds::Housekeeping hk(std::chrono::milliseconds(100), [this] {
      life_->poll_control();
      housekeeping();
    });
    hk.start();
    if (e_.mode != "lockstep")
      spdlog::info("amb-shore: loop scheduling {}", dds::enter_loop_priority(e_, "shore"));
    while (!dds::stop_requested().load() && !loop_->counters().final_answered) {
      sensor_->wait(std::chrono::milliseconds(100));
      loop_->serve();
    }
    loop_->publish_timing();
    hk.stop();  // its last tick publishes the final status
  }
  // The partial last batch; the monitor acknowledges every batch before we say we are done.
  log_->finish("amb-shore");
  command_->drain(std::chrono::seconds(10));
  command_->writer().wait_acknowledged(std::chrono::seconds(10));
  status_->wait_acknowledged(std::chrono::seconds(5));
  log_->writer().wait_acknowledged(std::chrono::seconds(30));
  controller_->deactivate();
  const ShoreCounters& c = loop_->counters();
  spdlog::info("amb-shore: {} updates, {} rejected samples, {} saturated, worst update {:.3g} us", c.updates,
               c.rejected_samples, c.saturated_updates, 1e6 * c.max_update_s);
  if (e_.mode != "lockstep") {
    const LoopTimingSummary t = summarize(loop_->timing());
    spdlog::info(
        "amb-shore: wake-up after reception p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us; update p50 {:.1f} "
        "us, p99 {:.1f} us, max {:.1f} us; loop delay departed from its design on {} samples",
        1e6 * t.wake_p50_s, 1e6 * t.wake_p99_s, 1e6 * t.wake_max_s, 1e6 * t.cost_p50_s, 1e6 * t.cost_p99_s,
        1e6 * t.cost_max_s, c.delay_departures);
  }
  life_->done(0, c.step);
  life_->linger();
  return 0;
}

}  // namespace amb::shore
