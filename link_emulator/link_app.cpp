#include "link_emulator/link_app.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <thread>

#include "core/link/wake_pacer.hpp"
#include "core/sim/msg_convert.hpp"
#include "link_emulator/realtime_pacing.hpp"

namespace amb::linkemu {

using eprosima::fastdds::dds::ConditionSeq;
using eprosima::fastdds::dds::WaitSet;

// Realtime mode, SCHED_FIFO priorities if the process may have them (else it stays as it is, and says so
// once): the loop above Fast DDS's threads (created by the main thread at the lower priority before the
// participants exist, and inheriting it), so that a reception never delays a release already being spun
// for. Both are above every SCHED_OTHER task of the host: on a loaded 2-core host a SCHED_OTHER reception
// thread wakes milliseconds late.
// Opt-in (environment AMB_LINK_SCHED_FIFO=1): on a host without a core to spare, FIFO threads that spin
// take the CPU from the rig and the controller (a loaded 2-core host lost the realtime beam that way).
constexpr int kLoopPriority = 40;
constexpr int kDdsThreadPriority = 30;

bool fifo_requested() {
  const char* v = std::getenv("AMB_LINK_SCHED_FIFO");
  return v != nullptr && std::string(v) == "1";
}

LinkApp::LinkApp(const sim::Experiment& e, const std::string& partition) : e_(e) {
  if (e_.mode != "lockstep" && fifo_requested())
    dds_threads_scheduling_ = raise_realtime_priority(kDdsThreadPriority);
  const std::string part = partition.empty() ? e_.dds.partition : partition;
  dds::ParticipantOptions o;
  o.qos_file = e_.dds.qos_file;
  o.partition = part;
  o.initial_peers = e_.dds.initial_peers;
  o.discovery_server = e_.dds.discovery_server;
  o.domain = e_.dds.subsea_domain;
  o.name = "amb-link-subsea";
  subsea_ = std::make_unique<dds::Participant>(o);
  o.domain = e_.dds.shore_domain;
  o.name = "amb-link-shore";
  shore_ = std::make_unique<dds::Participant>(o);
  const std::string control = dds::control_profile(e_.mode);
  sensor_in_ = std::make_unique<dds::Reader<amb::msg::SensorSamplePubSubType>>(*subsea_, dds::kSensorTopic,
                                                                               control, false);
  command_out_ = std::make_unique<dds::Writer<amb::msg::ActuatorCommandPubSubType>>(
      *subsea_, dds::kCommandTopic, control);
  sensor_out_ =
      std::make_unique<dds::Writer<amb::msg::SensorSamplePubSubType>>(*shore_, dds::kSensorTopic, control);
  command_in_ = std::make_unique<dds::Reader<amb::msg::ActuatorCommandPubSubType>>(
      *shore_, dds::kCommandTopic, control, false);
  log_ = std::make_unique<dds::LogPath<amb::msg::LinkSampleBatchPubSubType>>(*shore_, dds::kLinkLogTopic,
                                                                             e_.rig_id, e_.mode);
  stats_ = std::make_unique<dds::Writer<amb::msg::LinkStatsPubSubType>>(*shore_, dds::kLinkStatsTopic, "log");
  announcer_ = std::make_unique<dds::ProcessAnnouncer>("link", e_.rig_id, *subsea_, shore_.get());
  control_ = std::make_unique<dds::ControlListener>(*shore_, e_.rig_id);
  event_msg_.rig_id(e_.rig_id);
  const std::size_t channels = e_.rig == "beam" ? 1 : 4;
  if (e_.mode == "lockstep") {
    lockstep_ = std::make_unique<sim::LockstepLink>(e_.link, e_.sample_time_s, e_.min_loop_steps, channels);
  } else {
    rt_up_ = std::make_unique<link::RealtimeChannel<amb::msg::SensorSample>>(
        link::make_realtime_channel<amb::msg::SensorSample>(e_.link, link::Direction::kUplink));
    rt_dn_ = std::make_unique<link::RealtimeChannel<amb::msg::ActuatorCommand>>(
        link::make_realtime_channel<amb::msg::ActuatorCommand>(e_.link, link::Direction::kDownlink));
  }
}

void LinkApp::log_event(std::uint32_t direction, std::uint64_t step, std::int64_t delay_ns, bool dropped,
                        bool duplicated) {
  event_msg_.direction(direction);
  event_msg_.step(step);
  event_msg_.delay_ns(delay_ns);
  event_msg_.dropped(dropped);
  event_msg_.duplicated(duplicated);
  log_->batcher().append<0>(dds::monotonic_ns(), [this](amb::msg::LinkSampleBatch& b, std::size_t i) {
    b.event()[i] = event_msg_;
  });
}

void LinkApp::publish_stats(bool final) {
  for (std::uint32_t d = 0; d < 2; ++d) {
    link::DirectionStats* st = nullptr;
    double configured = 0.0;
    if (lockstep_) {
      st = d == 0 ? &lockstep_->uplink().stats() : &lockstep_->downlink().stats();
      configured = (d == 0 ? e_.uplink_steps : e_.downlink_steps) * e_.sample_time_s;
    } else {
      st = d == 0 ? &rt_up_->stats() : &rt_dn_->stats();
      configured = d == 0 ? rt_up_->direction().nominal_delay_s() : rt_dn_->direction().nominal_delay_s();
    }
    const link::StatsSnapshot s = st->snapshot(true);
    amb::msg::LinkStats m;
    m.rig_id(e_.rig_id);
    m.direction(d);
    m.received(s.received);
    m.forwarded(s.forwarded);
    m.dropped(s.dropped);
    m.duplicated(s.duplicated);
    m.delay_p50_s(final ? s.run_p50_s : s.window_p50_s);
    m.delay_p99_s(final ? s.run_p99_s : s.window_p99_s);
    m.delay_max_s(final ? s.run_max_s : s.window_max_s);
    m.configured_delay_s(configured);
    stats_->write(m);
  }
}

int LinkApp::run() {
  announcer_->announce(amb::msg::kStateStarting);
  const auto timeout = std::chrono::seconds(30);
  // The rig and the shore each read what we forward; the monitor reads our event batches.
  const bool matched = sensor_in_->wait_matched(1, timeout) && command_out_->wait_matched(1, timeout) &&
                       sensor_out_->wait_matched(1, timeout) && command_in_->wait_matched(1, timeout) &&
                       log_->writer().wait_matched(1, timeout);
  if (!matched) {
    spdlog::error(
        "amb-link: discovery timed out (rig sensor writers {}, rig command readers {}, shore sensor readers "
        "{}, shore command writers {}, monitor event-batch readers {})",
        sensor_in_->matched(), command_out_->matched(), sensor_out_->matched(), command_in_->matched(),
        log_->writer().matched());
    announcer_->announce(amb::msg::kStateFailed, 0, "discovery timed out");
    return 1;
  }
  announcer_->announce(amb::msg::kStateReady);
  spdlog::info(
      "amb-link: uplink {:.6g} s ({} samples), downlink {:.6g} s ({} samples), loop {} samples, mode {}",
      e_.uplink_steps * e_.sample_time_s, e_.uplink_steps, e_.downlink_steps * e_.sample_time_s,
      e_.downlink_steps, e_.loop_steps, e_.mode);
  if (!control_->wait_start(std::chrono::seconds(60))) {
    announcer_->announce(amb::msg::kStateFailed, 0, "no start");
    return 1;
  }
  announcer_->announce(amb::msg::kStateRunning);
  const int rc = lockstep_ ? run_lockstep() : run_realtime();
  // The partial last batch; the monitor acknowledges every batch before we say we are done.
  log_->finish("amb-link");
  publish_stats(true);
  log_->writer().wait_acknowledged(std::chrono::seconds(30));
  stats_->wait_acknowledged(std::chrono::seconds(5));
  announcer_->announce(rc == 0 ? amb::msg::kStateDone : amb::msg::kStateFailed);
  while (!dds::stop_requested().load()) {
    control_->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return rc;
}

int LinkApp::run_lockstep() {
  WaitSet ws;
  ws.attach_condition(sensor_in_->condition());
  ws.attach_condition(command_in_->condition());
  ConditionSeq active;
  amb::msg::SensorSample sm;
  amb::msg::ActuatorCommand cm, out;
  sim::RigCommand rc;
  const std::int64_t stats_every = std::max<std::int64_t>(1, std::llround(0.1 / e_.sample_time_s));
  std::int64_t resolved = 0;
  // Steps that need no shore command at all (j < min_loop_steps) are resolved at once.
  auto flush_resolved = [&] {
    // Resolve only the rig steps of the experiment (the pipeline could resolve a few beyond its end).
    while (resolved < e_.steps && lockstep_->next_rig_command(rc)) {
      sim::to_msg(rc, e_.rig_id, std::llround(static_cast<double>(rc.apply_step) * e_.sample_time_s * 1e9),
                  out);
      command_out_->write(out);
      ++resolved;
      if (resolved % stats_every == 0) publish_stats(false);
    }
  };
  flush_resolved();
  // Run until every rig step is resolved and every command the shore computed has been accounted for
  // (the last few are due after the end of the run and are never applied, but the monitor logs their hop).
  std::int64_t last_forwarded = -1, last_command = -1;
  bool final_seen = false;
  while (!dds::stop_requested().load() &&
         (resolved < e_.steps || !final_seen || last_command < last_forwarded)) {
    ws.wait(active, eprosima::fastrtps::Duration_t(0.1));
    control_->poll();
    while (sensor_in_->take(sm)) {
      const auto f = static_cast<std::int64_t>(sm.step());
      if (f + 1 >= e_.steps) final_seen = true;
      const sim::HopFate h = lockstep_->on_sensor(f);
      if (h.delivered) {
        sm.link_delay_ns(h.delay_ns);
        sensor_out_->write(sm);
        last_forwarded = f;
      }
      log_event(0, sm.step(), h.delay_ns, !h.delivered, h.duplicated);
    }
    while (command_in_->take(cm)) {
      sim::RigCommand in;
      sim::to_rig_command(cm, in);
      const sim::HopFate h =
          lockstep_->on_command(static_cast<std::int64_t>(cm.from_step()), in.command_V, cm.status_flags());
      log_event(1, cm.from_step(), h.delay_ns, !h.delivered, h.duplicated);
      last_command = static_cast<std::int64_t>(cm.from_step());
    }
    flush_resolved();
    log_->batcher().flush_due(dds::monotonic_ns());
  }
  ws.detach_condition(sensor_in_->condition());
  ws.detach_condition(command_in_->condition());
  return resolved >= e_.steps ? 0 : 1;
}

namespace {

// CLOCK_REALTIME minus CLOCK_MONOTONIC in ns: Fast DDS stamps receptions on the system clock.
std::int64_t realtime_minus_monotonic_ns() noexcept {
  timespec r{}, m{};
  clock_gettime(CLOCK_MONOTONIC, &m);
  clock_gettime(CLOCK_REALTIME, &r);
  return (static_cast<std::int64_t>(r.tv_sec) - m.tv_sec) * 1000000000LL + (r.tv_nsec - m.tv_nsec);
}

// Takes the next valid sample and when Fast DDS received it, on CLOCK_MONOTONIC: the reception stamp, not
// the moment this loop got round to taking it (it may have been spinning towards a release). Falls back to
// `now_ns` when the stamp is missing or implausible. REAL-TIME SAFE.
template <typename Sample>
bool take_received(eprosima::fastdds::dds::DataReader* reader, Sample& out, std::int64_t offset_ns,
                   std::int64_t now_ns, std::int64_t& arrival_ns) noexcept {
  eprosima::fastdds::dds::SampleInfo info;
  while (reader->take_next_sample(&out, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const std::int64_t received = info.reception_timestamp.to_ns() - offset_ns;
    arrival_ns = (received <= now_ns && now_ns - received < 100000000LL) ? received : now_ns;
    return true;
  }
  return false;
}

eprosima::fastrtps::Duration_t duration_from_ns(std::int64_t ns) noexcept {
  ns = std::max<std::int64_t>(0, ns);
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(ns / 1000000000LL),
                                        static_cast<std::uint32_t>(ns % 1000000000LL));
}

// Spins on CLOCK_MONOTONIC until `deadline_ns`; returns the time it left at. REAL-TIME SAFE.
std::int64_t spin_until_ns(std::int64_t deadline_ns) noexcept {
  std::int64_t now = dds::monotonic_ns();
  while (now < deadline_ns) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
    now = dds::monotonic_ns();
  }
  return now;
}

// A LinkSampleEvent waiting to be logged once the releases due at the same time have all gone out.
struct PendingEvent {
  std::uint32_t direction = 0;
  std::uint64_t step = 0;
  std::int64_t delay_ns = 0;
  bool duplicate = false;
};

}  // namespace

// The realtime loop, one thread for both directions (DESIGN.md section 3):
//
//   1. If the next release (or the 100 ms housekeeping) is further away than the pacer's lead, block on
//      the WaitSet of both readers with a timeout of exactly that time minus the lead: an arriving sample
//      wakes it, nothing polls.
//   2. Take every sample both readers hold and schedule it (release = source stamp - transport
//      compensation + delay; the arrival is Fast DDS's reception stamp).
//   3. If the next release is within the lead, spin to it and write every message due, both directions,
//      then log their LinkSampleEvents after the data has gone out (a full or 20 ms old batch of them is
//      written then: one reliable write per 48 events).
//
// The lead is what the host's wakeup latency needs (WakePacer: a quantile of the measured latencies of
// timed-out waits, capped so that spinning takes at most a fixed share of the time between releases).
// With time_base = "source_stamp" the sample is released early by the median latency of one DDS hop up to
// the application (sender's stamp to this loop waking on it, measured only on samples that woke the loop
// from its wait): the hop from the link to the receiver is the same kind of hop, so the delay from the
// sender's stamp to the receiver taking the sample is the configured one.
int LinkApp::run_realtime() {
  spdlog::info("amb-link: loop scheduling {} (Fast DDS threads: {})",
               fifo_requested() ? raise_realtime_priority(kLoopPriority)
                                : std::string("SCHED_OTHER (AMB_LINK_SCHED_FIFO unset)"),
               dds_threads_scheduling_);
  spdlog::info("amb-link: memory {}", lock_memory());
  WaitSet ws;
  ws.attach_condition(sensor_in_->condition());
  ws.attach_condition(command_in_->condition());
  ConditionSeq active;
  amb::msg::SensorSample sm;
  amb::msg::ActuatorCommand cm;
  link::Released<amb::msg::SensorSample> rs;
  link::Released<amb::msg::ActuatorCommand> rcmd;
  std::array<PendingEvent, 64> pending{};
  std::size_t n_pending = 0;
  auto flush_events = [&] {
    for (std::size_t i = 0; i < n_pending; ++i) {
      const PendingEvent& p = pending[i];
      log_event(p.direction, p.step, p.delay_ns, false, p.duplicate);
      log_->batcher().flush_due(dds::monotonic_ns());
    }
    n_pending = 0;
    log_->batcher().flush_due(dds::monotonic_ns());
  };
  auto add_event = [&](std::uint32_t direction, std::uint64_t step, std::int64_t delay_ns, bool duplicate) {
    if (n_pending == pending.size()) flush_events();
    pending[n_pending++] = PendingEvent{direction, step, delay_ns, duplicate};
  };
  const std::int64_t epoch = dds::monotonic_ns();
  rt_up_->start(epoch);
  rt_dn_->start(epoch);
  constexpr std::int64_t kStatsPeriod_ns = 100000000LL;
  constexpr std::int64_t kPollPeriod_ns = 20000000LL;
  std::int64_t next_stats = epoch + kStatsPeriod_ns;
  std::int64_t next_poll = epoch + kPollPeriod_ns;
  bool final_sensor_released = false;
  std::int64_t quiet_since = 0;
  const bool compensate = e_.link.realtime.time_base == link::TimeBase::kSourceStamp;
  // hop_rx_*: sender's stamp to Fast DDS's reception stamp (every sample); hop_app_*: to this loop waking
  // on the sample (clean samples only). The second includes the wakeup of the application thread, as the
  // receiver's hop does; the first is the fallback until it has enough samples.
  HopLatencyEstimator hop_rx_up, hop_rx_dn, hop_app_up, hop_app_dn;
  auto compensation = [](const HopLatencyEstimator& app, const HopLatencyEstimator& rx) {
    return app.estimate_ns() > 0 ? app.estimate_ns() : rx.estimate_ns();
  };
  link::WakePacer pacer;
  std::uint64_t waits = 0, data_wakes = 0, spins = 0, released = 0;
  while (!dds::stop_requested().load()) {
    std::int64_t now = dds::monotonic_ns();
    std::int64_t due = std::min(rt_up_->next_release_ns(), rt_dn_->next_release_ns());
    std::int64_t blocked_from = 0, woke = 0;
    if (!pacer.should_spin(now, due)) {
      const std::int64_t release_wake = pacer.block_until_ns(due);
      const std::int64_t wake = std::min({release_wake, next_stats, next_poll, now + kStatsPeriod_ns});
      if (wake > now) {
        blocked_from = now;
        const auto rc = ws.wait(active, duration_from_ns(wake - now));
        woke = dds::monotonic_ns();
        ++waits;
        if (rc == eprosima::fastrtps::types::ReturnCode_t::RETCODE_TIMEOUT) {
          if (wake == release_wake) pacer.on_timed_wake(wake, woke);
          blocked_from = 0;  // not woken by data: no clean hop sample
        } else {
          ++data_wakes;
        }
      }
    }
    const std::int64_t offset = realtime_minus_monotonic_ns();
    now = dds::monotonic_ns();
    std::int64_t arrival = 0;
    // A sample that Fast DDS received while the loop was blocked and that woke it gives a clean hop.
    auto clean = [&](std::int64_t arrival_ns) {
      return blocked_from != 0 && arrival_ns >= blocked_from && arrival_ns <= woke;
    };
    while (take_received(sensor_in_->get(), sm, offset, now, arrival)) {
      const std::int64_t stamp = sm.stamp_ns();
      hop_rx_up.add(arrival - stamp);
      if (clean(arrival)) hop_app_up.add(woke - stamp);
      rt_up_->schedule(sm, arrival, compensate ? stamp - compensation(hop_app_up, hop_rx_up) : stamp);
    }
    while (take_received(command_in_->get(), cm, offset, now, arrival)) {
      const std::int64_t stamp = cm.stamp_ns();
      hop_rx_dn.add(arrival - stamp);
      if (clean(arrival)) hop_app_dn.add(woke - stamp);
      rt_dn_->schedule(cm, arrival, compensate ? stamp - compensation(hop_app_dn, hop_rx_dn) : stamp);
    }
    now = dds::monotonic_ns();
    due = std::min(rt_up_->next_release_ns(), rt_dn_->next_release_ns());
    if (due != link::kNever && pacer.should_spin(now, due)) {
      now = spin_until_ns(due);
      pacer.on_release(due);
      ++spins;
      // Everything due goes out first (data, both directions), then the events.
      while (rt_up_->pop_due(now, rs)) {
        rs.message.link_delay_ns(rs.delay_ns);
        rs.message.link_release_ns(dds::monotonic_ns());
        sensor_out_->write(rs.message);
        add_event(0, rs.message.step(), rs.delay_ns, rs.duplicate);
        if ((rs.message.status_flags() & amb::msg::kSensorFinal) != 0) final_sensor_released = true;
        ++released;
      }
      while (rt_dn_->pop_due(now, rcmd)) {
        rcmd.message.link_delay_ns(rcmd.delay_ns);
        rcmd.message.link_release_ns(dds::monotonic_ns());
        if (rcmd.duplicate)
          rcmd.message.status_flags(rcmd.message.status_flags() | amb::msg::kCommandDuplicate);
        command_out_->write(rcmd.message);
        add_event(1, rcmd.message.from_step(), rcmd.delay_ns, rcmd.duplicate);
        ++released;
      }
      // Events wait while another release is about to fall due (they take longer than the data).
      const std::int64_t next_due = std::min(rt_up_->next_release_ns(), rt_dn_->next_release_ns());
      if (!pacer.should_spin(dds::monotonic_ns(), next_due)) flush_events();
    } else if (n_pending > 0) {
      flush_events();
    }
    if (now >= next_stats) {
      flush_events();
      publish_stats(false);
      next_stats += kStatsPeriod_ns;
    }
    if (now >= next_poll) {
      control_->poll();
      next_poll = now + kPollPeriod_ns;
    }
    // Done when the last sample has gone through and the line has been empty for a while.
    if (final_sensor_released && rt_up_->in_flight() == 0 && rt_dn_->in_flight() == 0) {
      flush_events();
      if (quiet_since == 0) quiet_since = now;
      if (now - quiet_since > 200000000LL) break;
    } else {
      quiet_since = 0;
    }
  }
  flush_events();
  spdlog::info(
      "amb-link: one-hop transport latency (median of the last {}): uplink {} ns, downlink {} ns{}; to DDS "
      "reception only: uplink {} ns, downlink {} ns",
      HopLatencyEstimator::kWindow, compensation(hop_app_up, hop_rx_up), compensation(hop_app_dn, hop_rx_dn),
      compensate ? " (released that much early)" : " (time_base = arrival: not compensated)",
      hop_rx_up.estimate_ns(), hop_rx_dn.estimate_ns());
  spdlog::info(
      "amb-link: pacing: {} waits ({} woken by data), {} spins, {} messages released; wakeup latency q{:.0f} "
      "{} ns, lead {} ns, mean time between spins {} ns",
      waits, data_wakes, spins, released, 100.0 * link::WakePacer::Options{}.quantile,
      pacer.latency_quantile_ns(), pacer.lead_ns(), pacer.mean_gap_ns());
  ws.detach_condition(sensor_in_->condition());
  ws.detach_condition(command_in_->condition());
  return 0;
}

}  // namespace amb::linkemu
