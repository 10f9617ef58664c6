#include "monitor/monitor_app.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <thread>

#include "core/dds/placement.hpp"
#include "core/dds/convert.hpp"
#include "core/monitor/log_metadata.hpp"
#include "core/monitor/run_folder.hpp"
#include "core/safety/rig_supervisor.hpp"
#include "tools/run_table.hpp"

namespace amb::monitorapp {

using eprosima::fastdds::dds::ConditionSeq;
using eprosima::fastdds::dds::WaitSet;

MonitorApp::MonitorApp(const experiment::Experiment& e, const std::string& partition,
                       const std::string& out_dir, int resumed)
    : e_(e), out_dir_(out_dir), resumed_(resumed) {
  spdlog::info("amb-monitor: placement: {}", dds::place_process(e_, "monitor"));
  subsea_ = std::make_unique<dds::Participant>(
      dds::participant_options(e_, e_.dds.subsea_domain, "amb-monitor-subsea", partition));
  shore_ = std::make_unique<dds::Participant>(
      dds::participant_options(e_, e_.dds.shore_domain, "amb-monitor-shore", partition));
  // The per-sample streams come in the producers' batches, reliable like the status topics (profile
  // "log_batch", or "log" in a QoS file without it): the monitor reads no control-path topic, which would
  // double every per-sample write of the rig, the link and the shore.
  const std::string batches = dds::log_batch_profile(*shore_);
  rig_log_ = std::make_unique<dds::Reader<amb::msg::RigLogBatchPubSubType>>(*subsea_, dds::kRigLogTopic,
                                                                            batches, false);
  rig_status_ = std::make_unique<dds::Reader<amb::msg::RigStatusPubSubType>>(*subsea_, dds::kRigStatusTopic,
                                                                             "log", false);
  shore_log_ = std::make_unique<dds::Reader<amb::msg::ShoreLogBatchPubSubType>>(*shore_, dds::kShoreLogTopic,
                                                                                batches, false);
  controller_status_ = std::make_unique<dds::Reader<amb::msg::ControllerStatusPubSubType>>(
      *shore_, dds::kControllerStatusTopic, "log", false);
  link_stats_ = std::make_unique<dds::Reader<amb::msg::LinkStatsPubSubType>>(*shore_, dds::kLinkStatsTopic,
                                                                             "log", false);
  link_log_ = std::make_unique<dds::Reader<amb::msg::LinkSampleBatchPubSubType>>(*shore_, dds::kLinkLogTopic,
                                                                                 batches, false);
  life_ = std::make_unique<dds::ProcessLifecycle>("monitor", e_.rig_id, *shore_, subsea_.get());

  // The log's metadata takes the rig's channel layout from the rig description.
  const plant::PlantInfo& info = e_.rig_info;
  std::filesystem::create_directories(out_dir_);
  const std::filesystem::path log_path = std::filesystem::path(out_dir_) / "log.h5";
  if (resumed_ > 0) {
    // The monitor before this one died mid-run: its log (readable up to its last flush) is kept, and this
    // one logs on in a new log.h5 from the first batch it gets. The batches in between are lost.
    rig_batches_.count_from_first = shore_batches_.count_from_first = link_batches_.count_from_first = true;
    if (std::filesystem::exists(log_path)) {
      previous_log_ = "log.part" + std::to_string(resumed_) + ".h5";
      std::filesystem::rename(log_path, std::filesystem::path(out_dir_) / previous_log_);
    }
    spdlog::warn("amb-monitor: restart {} of this run's monitor: logging on; the log before is {}", resumed_,
                 previous_log_.empty() ? "lost (none was left)" : previous_log_);
  }
  log_ = std::make_unique<monitor::SampleLogWriter>((std::filesystem::path(out_dir_) / "log.h5").string(),
                                                    monitor::log_metadata(e_));
  live_ = std::make_unique<monitor::LiveMetrics>(info.sensor_channels, info.clearance_m);
  channel_names_ = info.sensor_channels;
  // The rig's longest landing in simulated time (its own bound), and five times that for a lockstep rig
  // slower than real time.
  landing_wall_s_ = 5.0 * static_cast<double>(safety::max_landing_steps(e_)) * e_.sample_time_s;
  displacement_unit_ = info.displacement_unit;
}

void MonitorApp::note_resumed(const monitor::TruthRecord& first) {
  resumed_at_step_ = first.step;
  if (resumed_ == 0) return;
  // The gap is an event of the log.
  monitor::EventRecord ev;
  ev.time_s = first.time_s;
  ev.step = first.step;
  ev.value = static_cast<double>(first.step);
  std::snprintf(ev.kind.data(), ev.kind.size(), "monitor_restart");
  std::snprintf(ev.text.data(), ev.text.size(), "monitor restart %d: logging resumed at step %llu; before: %s",
                resumed_, static_cast<unsigned long long>(first.step),
                previous_log_.empty() ? "lost" : previous_log_.c_str());
  log_->append(ev);
  spdlog::info("amb-monitor: logging resumed at step {} ({:.3f} s)", first.step, first.time_s);
}

void MonitorApp::unpack(const amb::msg::RigLogBatch& b) {
  rig_batches_.add(b.batch_seq());
  monitor::TruthRecord t;
  monitor::SensorRecord s;
  monitor::CommandRecord c;
  const auto steps = static_cast<std::uint64_t>(e_.steps);
  for (std::size_t i = 0; i < std::min<std::size_t>(b.step_count(), b.sensor().size()); ++i) {
    // After the experiment's last step the rig only lands: it publishes no samples then.
    if (b.sensor()[i].step() < steps) {
      dds::to_record(b.sensor()[i], s);
      log_->append(monitor::Stream::kSensorSubsea, s);
      ++sensor_subsea_count_;
    }
    dds::to_record(b.truth()[i], t);
    if (resumed_at_step_ == UINT64_MAX) note_resumed(t);
    log_->append(t);  // a landing row goes to the landing's own dataset
    live_->add(t.time_s, t.displacement_bearing_m.data(), t.speed_rad_s, last_link_delay_s_);
    if (t.landing_phase == amb::msg::kLandingPhaseNone) {
      ++truth_count_;
    } else {
      if (landing_start_ == kNotLanding) landing_start_ = t.step;
      if (t.landing_phase == amb::msg::kLandingPhaseLanded) landed_ = true;
    }
  }
  for (std::size_t i = 0; i < std::min<std::size_t>(b.command_count(), b.command().size()); ++i) {
    dds::to_record(b.command()[i], c);
    log_->append(monitor::Stream::kCommandSubsea, c);
    ++command_subsea_count_;
  }
}

void MonitorApp::unpack(const amb::msg::ShoreLogBatch& b) {
  shore_batches_.add(b.batch_seq());
  monitor::SensorRecord s;
  monitor::CommandRecord c;
  for (std::size_t i = 0; i < std::min<std::size_t>(b.sensor_count(), b.sensor().size()); ++i) {
    dds::to_record(b.sensor()[i], s);
    log_->append(monitor::Stream::kSensorShore, s);
    ++sensor_shore_count_;
  }
  for (std::size_t i = 0; i < std::min<std::size_t>(b.command_count(), b.command().size()); ++i) {
    dds::to_record(b.command()[i], c);
    log_->append(monitor::Stream::kCommandShore, c);
    ++command_shore_count_;
  }
}

void MonitorApp::unpack(const amb::msg::LinkSampleBatch& b) {
  link_batches_.add(b.batch_seq());
  monitor::LinkSampleRecord r;
  for (std::size_t i = 0; i < std::min<std::size_t>(b.event_count(), b.event().size()); ++i) {
    dds::to_record(b.event()[i], r);
    log_->append(r);
    if (r.direction == 0) {
      ++uplink_events_;
      if (r.dropped != 0) ++uplink_dropped_;
      last_link_delay_s_ = 1e-9 * static_cast<double>(r.delay_ns);
    } else {
      ++downlink_events_;
    }
  }
}

bool MonitorApp::drain() {
  bool any = false;
  while (rig_log_->take(*rig_batch_)) {
    if (rig_batch_->rig_id() != e_.rig_id) continue;
    unpack(*rig_batch_);
    any = true;
  }
  while (shore_log_->take(*shore_batch_)) {
    if (shore_batch_->rig_id() != e_.rig_id) continue;
    unpack(*shore_batch_);
    any = true;
  }
  while (link_log_->take(*link_batch_)) {
    if (link_batch_->rig_id() != e_.rig_id) continue;
    unpack(*link_batch_);
    any = true;
  }
  {
    amb::msg::RigStatus m;
    monitor::RigStatusRecord r;
    while (rig_status_->take(m)) {
      dds::to_record(m, r);
      log_->append(r);
      any = true;
    }
  }
  {
    amb::msg::ControllerStatus m;
    monitor::ControllerStatusRecord r;
    while (controller_status_->take(m)) {
      dds::to_record(m, r);
      log_->append(r);
      any = true;
    }
  }
  {
    amb::msg::LinkStats m;
    monitor::LinkStatsRecord r;
    while (link_stats_->take(m)) {
      dds::to_record(m, r);
      log_->append(r);
      any = true;
    }
  }
  return any;
}

int MonitorApp::run() {
  // Ready once every producer of a log batch is matched: a batch written before would be lost to us.
  const bool matched = life_->discover(
      [&] { return rig_log_->matched() >= 1 && shore_log_->matched() >= 1 && link_log_->matched() >= 1; },
      [&] {
        return "rig log writers " + std::to_string(rig_log_->matched()) + ", shore log writers " +
               std::to_string(shore_log_->matched()) + ", link log writers " +
               std::to_string(link_log_->matched());
      });
  if (!matched) return 1;
  life_->ready();
  WaitSet ws;
  for (eprosima::fastdds::dds::Condition* c :
       {&rig_log_->condition(), &shore_log_->condition(), &link_log_->condition(), &rig_status_->condition(),
        &controller_status_->condition(), &link_stats_->condition()}) {
    ws.attach_condition(*c);
  }
  ConditionSeq active;
  const auto t0 = std::chrono::steady_clock::now();
  auto last_status = t0;
  auto last_flush = t0;
  std::uint64_t last_truth = 0;
  const auto expected = static_cast<std::uint64_t>(e_.steps);
  // The truth stream ends where a landing begins (the landing's rows are in their own dataset).
  auto expected_truth = [&] { return std::min(expected, landing_start_); };
  // A monitor that joined mid-run (a restart) counts from the first step it got.
  auto skipped = [&] { return resumed_ > 0 && resumed_at_step_ != UINT64_MAX ? resumed_at_step_ : 0; };
  std::chrono::steady_clock::time_point complete_at{};
  bool interrupted = false;
  while (true) {
    ws.wait(active, eprosima::fastrtps::Duration_t(0.05));
    life_->poll_control();
    drain();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_status >= std::chrono::duration<double>(e_.status_period_s)) {
      const double dt = std::chrono::duration<double>(now - last_status).count();
      spdlog::info("{} | {:.0f}% of {} samples",
                   monitor::format_status_line(live_->snapshot(dt), channel_names_, displacement_unit_),
                   100.0 * static_cast<double>(truth_count_) / static_cast<double>(expected), expected);
      live_->reset_interval();
      last_status = now;
      last_truth = truth_count_;
    }
    if (now - last_flush > std::chrono::seconds(1)) {
      log_->flush();
      last_flush = now;
    }
    if (dds::stop_requested().load()) {
      interrupted = truth_count_ + skipped() < expected_truth();
      break;
    }
    // Complete: every truth sample, and (lockstep, where nothing may be lost) every sample of every
    // stream accounted for: the shore got each sample the uplink delivered and answered each one, the
    // rig got one command per step, the link reported both hops. Realtime: a short grace period.
    if (truth_count_ + skipped() >= expected_truth()) {
      if (complete_at == std::chrono::steady_clock::time_point{}) complete_at = now;
      // With the landing on, the log ends with it: the rig lands after the experiment's last step.
      bool all = sensor_subsea_count_ + skipped() >= expected && (!e_.landing.enabled || landed_);
      if (e_.mode == "lockstep") {
        all = all && command_subsea_count_ >= expected && uplink_events_ >= expected &&
              sensor_shore_count_ + uplink_dropped_ >= expected &&
              command_shore_count_ >= sensor_shore_count_ && downlink_events_ >= command_shore_count_;
      }
      const auto grace =
          e_.mode == "lockstep" ? std::chrono::milliseconds(50) : std::chrono::milliseconds(500);
      const auto patience = std::chrono::seconds(20) + std::chrono::duration_cast<std::chrono::seconds>(
          std::chrono::duration<double>(e_.landing.enabled ? landing_wall_s_ : 0.0));
      if ((all && now - complete_at > grace) || now - complete_at > patience) {
        if (!all) spdlog::warn("amb-monitor: streams still incomplete 20 s after the last truth sample");
        break;
      }
    }
  }
  (void)last_truth;
  drain();
  log_->close();
  // A lost batch is already a gap in the streams it carried; say which producer lost it.
  for (const auto& [name, count] : {std::pair{"rig", &rig_batches_}, std::pair{"shore", &shore_batches_},
                                    std::pair{"link", &link_batches_}}) {
    if (count->lost > 0)
      spdlog::warn("amb-monitor: {} of the {} log batches were lost ({} received)", count->lost, name,
                   count->received);
  }
  spdlog::info("amb-monitor: log closed with {} truth samples; writing the run folder", truth_count_);
  monitor::RunExtras extras;
  extras.summary_extra["producer"] = "amb-run";
  // [hardware]: on a board or a card the rig has no plant truth; its truth stream carries the sensors' view.
  extras.summary_extra["hardware"] = e_.hardware.kind;
  extras.summary_extra["plant_truth"] = e_.hardware.simulated();
  if (!e_.hardware.simulated())
    extras.summary_extra["sample_source"] = "sensors (hardware " + e_.hardware.kind + ": no plant truth)";
  if (interrupted) extras.summary_extra["interrupted"] = true;
  if (resumed_ > 0) {
    extras.summary_extra["monitor_restart"] = {
        {"restarts", resumed_},
        {"previous_log", previous_log_.empty() ? nlohmann::json(nullptr) : nlohmann::json(previous_log_)},
        {"resumed_at_step", resumed_at_step_ == UINT64_MAX ? nlohmann::json(nullptr) : nlohmann::json(resumed_at_step_)}};
  }
  extras.summary_extra["log_batches"] = {
      {"rig", {{"received", rig_batches_.received}, {"lost", rig_batches_.lost}}},
      {"shore", {{"received", shore_batches_.received}, {"lost", shore_batches_.lost}}},
      {"link", {{"received", link_batches_.received}, {"lost", link_batches_.lost}}}};
  const auto summary =
      monitor::write_run_folder((std::filesystem::path(out_dir_) / "log.h5").string(), out_dir_, extras);
  // The final line says whether the run passed, and why not: a realtime run the host could not keep
  // up with must not look like a pass.
  const bool ok = summary.value("ok", false);
  std::string why;
  for (const auto& r : summary.value("not_ok_reasons", nlohmann::json::array())) {
    why += (why.empty() ? "" : "; ") + r.get<std::string>();
  }
  if (ok) {
    spdlog::info("amb-monitor: run folder written: ok");
  } else {
    spdlog::warn("amb-monitor: run folder written: NOT ok: {}", why.empty() ? "see summary.json" : why);
  }
  life_->done(0, truth_count_, ok ? "ok" : "not ok");
  life_->linger();
  return interrupted ? 1 : 0;
}

}  // namespace amb::monitorapp
