#include "link_emulator/link_app.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <thread>

#include "core/dds/convert.hpp"
#include "core/dds/placement.hpp"
#include "link_emulator/realtime_pacing.hpp"

namespace amb::linkemu {

// Realtime mode, SCHED_FIFO priorities if the process may have them (else it stays as it is, and says so
// once): the backstop release thread above Fast DDS's threads (created by the main thread at the lower
// priority before the participants exist, and inheriting it; the receptions and the releases they carry
// run on them), so that a burst of receptions never delays a timed release that is due. Both are above
// every SCHED_OTHER task of the host: on a loaded 2-core host a SCHED_OTHER reception thread wakes
// milliseconds late.
// The experiment's [run.placement.link] sets CPUs and priorities (dds::place_process); without it, the
// environment AMB_LINK_SCHED_FIFO=1 gives the priorities below (the benches use it). Opt-in: on a host
// without a core to spare, FIFO threads take the CPU from the rig and the controller (a loaded 2-core host
// lost the realtime beam that way when the loop still spun).
constexpr int kLoopPriority = 40;
constexpr int kDdsThreadPriority = 30;

bool fifo_requested() {
  const char* v = std::getenv("AMB_LINK_SCHED_FIFO");
  return v != nullptr && std::string(v) == "1";
}

LinkApp::LinkApp(const experiment::Experiment& e, const std::string& partition) : e_(e) {
  placed_ = e_.run.placement.count("link") > 0;
  if (placed_)
    dds_threads_scheduling_ = dds::place_process(e_, "link");
  else if (e_.mode != "lockstep" && fifo_requested())
    dds_threads_scheduling_ = raise_realtime_priority(kDdsThreadPriority);
  subsea_ = std::make_unique<dds::Participant>(
      dds::participant_options(e_, e_.dds.subsea_domain, "amb-link-subsea", partition));
  shore_ = std::make_unique<dds::Participant>(
      dds::participant_options(e_, e_.dds.shore_domain, "amb-link-shore", partition));
  const std::string control = dds::control_profile(e_.mode);
  sensor_in_ = std::make_unique<dds::Reader<amb::msg::SensorSamplePubSubType>>(*subsea_, dds::kSensorTopic,
                                                                               control, false);
  command_out_ = std::make_unique<dds::ControlWriter<amb::msg::ActuatorCommandPubSubType>>(
      *subsea_, dds::kCommandTopic, e_.mode);
  sensor_out_ = std::make_unique<dds::ControlWriter<amb::msg::SensorSamplePubSubType>>(
      *shore_, dds::kSensorTopic, e_.mode);
  command_in_ = std::make_unique<dds::Reader<amb::msg::ActuatorCommandPubSubType>>(
      *shore_, dds::kCommandTopic, control, false);
  log_ = std::make_unique<dds::LogPath<amb::msg::LinkSampleBatchPubSubType>>(*shore_, dds::kLinkLogTopic,
                                                                             e_.rig_id, e_.mode);
  stats_ = std::make_unique<dds::Writer<amb::msg::LinkStatsPubSubType>>(*shore_, dds::kLinkStatsTopic, "log");
  life_ = std::make_unique<dds::ProcessLifecycle>("link", e_.rig_id, *shore_, subsea_.get());
  loop_ =
      std::make_unique<LinkLoop>(e_, *sensor_in_, *sensor_out_, *command_in_, *command_out_, log_->batcher());
  // Before READY: locking takes tens of milliseconds, which after START would lose the first samples.
  if (e_.mode != "lockstep" && !placed_) spdlog::info("amb-link: memory {}", lock_memory());
}

void LinkApp::publish_stats(bool final) {
  LinkSnapshot s;
  loop_->stats_box().read(s);
  if (s.seq == 0 || (!final && s.seq == published_seq_)) return;  // nothing new since the last publication
  published_seq_ = s.seq;
  amb::msg::LoopTiming timing;  // the release passes serve both directions
  dds::to_msg(summarize(s.timing), timing);
  for (std::uint32_t d = 0; d < 2; ++d) {
    const link::StatsSnapshot& st = s.direction[d];
    amb::msg::LinkStats m;
    m.rig_id(e_.rig_id);
    m.direction(d);
    m.received(st.received);
    m.forwarded(st.forwarded);
    m.dropped(st.dropped);
    m.duplicated(st.duplicated);
    m.delay_p50_s(final ? st.run_p50_s : st.window_p50_s);
    m.delay_p99_s(final ? st.run_p99_s : st.window_p99_s);
    m.delay_max_s(final ? st.run_max_s : st.window_max_s);
    m.configured_delay_s(s.configured_delay_s[d]);
    m.timing(timing);
    stats_->write(m);
  }
}

int LinkApp::run() {
  // The rig and the shore each read what we forward; the monitor reads our event batches.
  const bool matched = life_->discover(
      [&] {
        return sensor_in_->matched() >= 1 && command_out_->matched() >= 1 && sensor_out_->matched() >= 1 &&
               command_in_->matched() >= 1 && log_->writer().matched() >= 1;
      },
      [&] {
        return "rig sensor writers " + std::to_string(sensor_in_->matched()) + ", rig command readers " +
               std::to_string(command_out_->matched()) + ", shore sensor readers " +
               std::to_string(sensor_out_->matched()) + ", shore command writers " +
               std::to_string(command_in_->matched()) + ", monitor event-batch readers " +
               std::to_string(log_->writer().matched());
      });
  if (!matched) return 1;
  life_->ready();
  spdlog::info(
      "amb-link: uplink {:.6g} s ({} samples), downlink {:.6g} s ({} samples), loop {} samples, mode {}",
      e_.uplink_steps * e_.sample_time_s, e_.uplink_steps, e_.downlink_steps * e_.sample_time_s,
      e_.downlink_steps, e_.loop_steps, e_.mode);
  if (!life_->wait_start()) return 1;
  int rc = 0;
  {
    dds::Housekeeping hk(std::chrono::milliseconds(100), [this] {
      life_->poll_control();
      publish_stats(false);
    });
    hk.start();
    rc = e_.mode == "lockstep" ? run_lockstep() : run_realtime();
    hk.stop();
  }
  // What is still queued, the partial last batch; the monitor acknowledges every batch before we say we
  // are done.
  sensor_out_->drain(std::chrono::seconds(10));
  command_out_->drain(std::chrono::seconds(10));
  log_->finish("amb-link");
  loop_->snapshot_stats();
  publish_stats(true);
  log_->writer().wait_acknowledged(std::chrono::seconds(30));
  stats_->wait_acknowledged(std::chrono::seconds(5));
  life_->done(rc);
  life_->linger();
  return rc;
}

int LinkApp::run_lockstep() {
  while (!dds::stop_requested().load() && !loop_->lockstep_done()) loop_->lockstep_serve(100000000LL);
  return loop_->resolved_steps() >= e_.steps ? 0 : 1;
}

int LinkApp::run_realtime() {
  spdlog::info(
      "amb-link: backstop release thread scheduling {} (Fast DDS threads, where the receptions and the "
      "releases they carry run: {})",
      placed_            ? dds::enter_loop_priority(e_, "link")
      : fifo_requested() ? raise_realtime_priority(kLoopPriority)
                         : std::string("SCHED_OTHER (no placement, AMB_LINK_SCHED_FIFO unset)"),
      dds_threads_scheduling_);
  fine_timer_slack();  // the backstop sleeps to the microsecond; SCHED_OTHER's default slack is 50 us
  loop_->realtime_start(dds::monotonic_ns());
  while (!dds::stop_requested().load() && loop_->realtime_iteration()) {
  }
  loop_->realtime_stop();
  loop_->flush_events();
  spdlog::info(
      "amb-link: one-hop transport latency (median of the last {}): uplink {} ns, downlink {} ns{}; to DDS "
      "reception only: uplink {} ns, downlink {} ns",
      HopLatencyEstimator::kWindow, loop_->hop_compensation_ns(0), loop_->hop_compensation_ns(1),
      loop_->compensates() ? " (released that much early)" : " (time_base = arrival: not compensated)",
      loop_->hop_reception_ns(0), loop_->hop_reception_ns(1));
  const PacingCounters& p = loop_->pacing();
  spdlog::info(
      "amb-link: pacing: {} messages released, {} on arrival (in {} passes on the reception threads), {} by "
      "the backstop (in {} passes); {} passes handed over to the thread holding the release side; {} "
      "reception callbacks; the backstop slept {} times ({} while arrivals carried, {} cut short by a "
      "reception), timed sleeps asked {} ns early (median wake-up latency); carried while callbacks come "
      "at most {} ns apart",
      p.released, p.released_by[0], p.passes_by[0], p.released_by[1], p.passes_by[1],
      loop_->passes_handed_over(), loop_->reception_callbacks(), p.waits, p.carried_waits, p.data_wakes,
      loop_->wake_lead_ns(), loop_->carry_max_interval_ns());
  auto timing_line = [](const char* what, const LoopTimingSummary& t) {
    spdlog::info(
        "amb-link: release timing{}: {} passes, {} releases behind schedule (> 1 sample); wake (write - due) "
        "p50/p99/p99.9/max {:.1f}/{:.1f}/{:.1f}/{:.1f} us; cost of a pass p50/p99/p99.9/max "
        "{:.1f}/{:.1f}/{:.1f}/{:.1f} us",
        what, t.iterations, t.behind_schedule, 1e6 * t.wake_p50_s, 1e6 * t.wake_p99_s, 1e6 * t.wake_p999_s,
        1e6 * t.wake_max_s, 1e6 * t.cost_p50_s, 1e6 * t.cost_p99_s, 1e6 * t.cost_p999_s, 1e6 * t.cost_max_s);
  };
  timing_line("", summarize(loop_->timing()));
  timing_line(" on arrival", summarize(loop_->path_timing(0)));
  timing_line(" by the backstop", summarize(loop_->path_timing(1)));
  return 0;
}

}  // namespace amb::linkemu
