#include "link_emulator/link_loop.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>

#include "core/dds/app.hpp"
#include "core/dds/convert.hpp"

namespace amb::linkemu {

namespace {

constexpr std::int64_t kStatsPeriod_ns = 100000000LL;

// CLOCK_REALTIME minus CLOCK_MONOTONIC in ns: Fast DDS stamps receptions on the system clock.
std::int64_t realtime_minus_monotonic_ns() noexcept {
  timespec r{}, m{};
  clock_gettime(CLOCK_MONOTONIC, &m);
  clock_gettime(CLOCK_REALTIME, &r);
  return (static_cast<std::int64_t>(r.tv_sec) - m.tv_sec) * 1000000000LL + (r.tv_nsec - m.tv_nsec);
}

// Takes the next valid sample and when Fast DDS received it, on CLOCK_MONOTONIC: the reception stamp, not
// the moment this loop got round to taking it (it may have been spinning towards a release). Falls back to
// `now_ns` when the stamp is missing or implausible.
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

// Spins on CLOCK_MONOTONIC until `deadline_ns`; returns the time it left at.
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

std::int64_t compensation(const HopLatencyEstimator& app, const HopLatencyEstimator& rx) noexcept {
  return app.estimate_ns() > 0 ? app.estimate_ns() : rx.estimate_ns();
}

}  // namespace

LinkLoop::LinkLoop(const experiment::Experiment& e, SensorReader& sensor_in, SensorWriter& sensor_out,
                   CommandReader& command_in, CommandWriter& command_out, Log& log)
    : e_(e),
      sensor_in_(sensor_in),
      sensor_out_(sensor_out),
      command_in_(command_in),
      command_out_(command_out),
      log_(log) {
  ws_.attach_condition(sensor_in_.condition());
  ws_.attach_condition(command_in_.condition());
  active_.reserve(4);
  event_.rig_id(e_.rig_id);
  stats_every_ = std::max<std::int64_t>(1, std::llround(0.1 / e_.sample_time_s));
  if (e_.mode == "lockstep") {
    lockstep_ = std::make_unique<link::LockstepLink>(e_.link, e_.sample_time_s, e_.min_loop_steps,
                                                     e_.rig_info.command_channels.size());
    snapshot_.configured_delay_s = {e_.uplink_steps * e_.sample_time_s, e_.downlink_steps * e_.sample_time_s};
  } else {
    rt_up_ = std::make_unique<link::RealtimeChannel<amb::msg::SensorSample>>(
        link::make_realtime_channel<amb::msg::SensorSample>(e_.link, link::Direction::kUplink));
    rt_dn_ = std::make_unique<link::RealtimeChannel<amb::msg::ActuatorCommand>>(
        link::make_realtime_channel<amb::msg::ActuatorCommand>(e_.link, link::Direction::kDownlink));
    snapshot_.configured_delay_s = {rt_up_->direction().nominal_delay_s(),
                                    rt_dn_->direction().nominal_delay_s()};
    compensate_ = e_.link.realtime.time_base == link::TimeBase::kSourceStamp;
  }
}

LinkLoop::~LinkLoop() {
  ws_.detach_condition(sensor_in_.condition());
  ws_.detach_condition(command_in_.condition());
}

void LinkLoop::log_event(std::uint32_t direction, std::uint64_t step, const link::HopFate& fate) noexcept {
  dds::to_msg(e_.rig_id, direction, step, fate, event_);
  log_.append<0>(dds::monotonic_ns(),
                 [this](amb::msg::LinkSampleBatch& b, std::size_t i) { b.event()[i] = event_; });
}

void LinkLoop::snapshot_stats() noexcept {
  for (int d = 0; d < 2; ++d) {
    link::DirectionStats& st = lockstep_
                                   ? (d == 0 ? lockstep_->uplink().stats() : lockstep_->downlink().stats())
                                   : (d == 0 ? rt_up_->stats() : rt_dn_->stats());
    snapshot_.direction[static_cast<std::size_t>(d)] = st.snapshot(true);
  }
  ++snapshot_.seq;
  stats_box_.write(snapshot_);
}

// --- lockstep -----------------------------------------------------------------------------------------

void LinkLoop::flush_resolved() noexcept {
  // Resolve only the rig steps of the experiment (the pipeline could resolve a few beyond its end).
  while (resolved_ < e_.steps && lockstep_->next_rig_command(rc_)) {
    dds::to_msg(rc_, e_.rig_id, std::llround(static_cast<double>(rc_.apply_step) * e_.sample_time_s * 1e9),
                out_);
    command_out_.write(out_);
    ++resolved_;
    if (resolved_ % stats_every_ == 0) snapshot_stats();
  }
}

void LinkLoop::lockstep_serve(std::int64_t timeout_ns) noexcept {
  // Steps that need no shore command at all (j < min_loop_steps) are resolved at once.
  flush_resolved();
  active_.clear();
  ws_.wait(active_, duration_from_ns(timeout_ns));
  while (sensor_in_.take(sm_)) {
    const auto f = static_cast<std::int64_t>(sm_.step());
    if (f + 1 >= e_.steps) final_seen_ = true;
    const link::HopFate h = lockstep_->on_sensor(f);
    if (h.delivered) {
      sm_.link_delay_ns(h.delay_ns);
      sensor_out_.write(sm_);
      last_forwarded_ = f;
    }
    log_event(0, sm_.step(), h);
  }
  while (command_in_.take(cm_)) {
    dds::to_rig_command(cm_, rc_);
    const link::HopFate h =
        lockstep_->on_command(static_cast<std::int64_t>(cm_.from_step()), rc_.command_V, cm_.status_flags());
    log_event(1, cm_.from_step(), h);
    last_command_ = static_cast<std::int64_t>(cm_.from_step());
  }
  flush_resolved();
  log_.flush_due(dds::monotonic_ns());
}

bool LinkLoop::lockstep_done() const noexcept {
  // Every rig step resolved, and every command the shore computed accounted for (the last few are due
  // after the end of the run and are never applied, but the monitor logs their hop).
  return resolved_ >= e_.steps && final_seen_ && last_command_ >= last_forwarded_;
}

// --- realtime -----------------------------------------------------------------------------------------

void LinkLoop::add_event(std::uint32_t direction, std::uint64_t step, std::int64_t delay_ns,
                         bool duplicate) noexcept {
  if (n_pending_ == pending_.size()) flush_events();
  pending_[n_pending_++] = PendingEvent{direction, step, delay_ns, duplicate};
}

void LinkLoop::flush_events() noexcept {
  for (std::size_t i = 0; i < n_pending_; ++i) {
    const PendingEvent& p = pending_[i];
    log_event(p.direction, p.step, link::HopFate{true, p.duplicate, 0, p.delay_ns});
    log_.flush_due(dds::monotonic_ns());
  }
  n_pending_ = 0;
  log_.flush_due(dds::monotonic_ns());
}

void LinkLoop::realtime_start(std::int64_t epoch_ns) noexcept {
  rt_up_->start(epoch_ns);
  rt_dn_->start(epoch_ns);
  next_stats_ns_ = epoch_ns + kStatsPeriod_ns;
}

std::int64_t LinkLoop::hop_compensation_ns(int d) const noexcept {
  return compensation(hop_app_[d], hop_rx_[d]);
}
std::int64_t LinkLoop::hop_reception_ns(int d) const noexcept { return hop_rx_[d].estimate_ns(); }

// One pass of the realtime loop, one thread for both directions (docs/architecture.md section 4):
//
//   1. If the next release (or the 100 ms statistics snapshot) is further away than the pacer's lead,
//      block on the WaitSet of both readers with a timeout of exactly that time minus the lead: an
//      arriving sample wakes it, nothing polls.
//   2. Take every sample both readers hold and schedule it (release = source stamp - transport
//      compensation + delay; the arrival is Fast DDS's reception stamp).
//   3. If the next release is within the lead, spin to it and write every message due, both directions,
//      then log their LinkSampleEvents after the data has gone out.
//
// The lead is what the host's wakeup latency needs (WakePacer: a quantile of the measured latencies of
// timed-out waits, capped so that spinning takes at most a fixed share of the time between releases).
// With time_base = "source_stamp" the sample is released early by the median latency of one DDS hop up to
// the application (sender's stamp to this loop waking on it, measured only on samples that woke the loop
// from its wait): the hop from the link to the receiver is the same kind of hop, so the delay from the
// sender's stamp to the receiver taking the sample is the configured one.
bool LinkLoop::realtime_iteration() noexcept {
  std::int64_t now = dds::monotonic_ns();
  std::int64_t due = std::min(rt_up_->next_release_ns(), rt_dn_->next_release_ns());
  std::int64_t blocked_from = 0, woke = 0;
  if (!pacer_.should_spin(now, due)) {
    const std::int64_t release_wake = pacer_.block_until_ns(due);
    const std::int64_t wake = std::min({release_wake, next_stats_ns_, now + kStatsPeriod_ns});
    if (wake > now) {
      blocked_from = now;
      active_.clear();
      const auto rc = ws_.wait(active_, duration_from_ns(wake - now));
      woke = dds::monotonic_ns();
      ++pacing_.waits;
      if (rc == eprosima::fastrtps::types::ReturnCode_t::RETCODE_TIMEOUT) {
        if (wake == release_wake) pacer_.on_timed_wake(wake, woke);
        blocked_from = 0;  // not woken by data: no clean hop sample
      } else {
        ++pacing_.data_wakes;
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
  while (take_received(sensor_in_.get(), sm_, offset, now, arrival)) {
    const std::int64_t stamp = sm_.stamp_ns();
    hop_rx_[0].add(arrival - stamp);
    if (clean(arrival)) hop_app_[0].add(woke - stamp);
    rt_up_->schedule(sm_, arrival, compensate_ ? stamp - compensation(hop_app_[0], hop_rx_[0]) : stamp);
  }
  while (take_received(command_in_.get(), cm_, offset, now, arrival)) {
    const std::int64_t stamp = cm_.stamp_ns();
    hop_rx_[1].add(arrival - stamp);
    if (clean(arrival)) hop_app_[1].add(woke - stamp);
    rt_dn_->schedule(cm_, arrival, compensate_ ? stamp - compensation(hop_app_[1], hop_rx_[1]) : stamp);
  }
  now = dds::monotonic_ns();
  due = std::min(rt_up_->next_release_ns(), rt_dn_->next_release_ns());
  if (due != link::kNever && pacer_.should_spin(now, due)) {
    now = spin_until_ns(due);
    pacer_.on_release(due);
    ++pacing_.spins;
    // Everything due goes out first (data, both directions), then the events.
    while (rt_up_->pop_due(now, rs_)) {
      rs_.message.link_delay_ns(rs_.delay_ns);
      rs_.message.link_release_ns(dds::monotonic_ns());
      sensor_out_.write(rs_.message);
      add_event(0, rs_.message.step(), rs_.delay_ns, rs_.duplicate);
      if ((rs_.message.status_flags() & amb::msg::kSensorFinal) != 0) final_sensor_released_ = true;
      ++pacing_.released;
    }
    while (rt_dn_->pop_due(now, rcmd_)) {
      rcmd_.message.link_delay_ns(rcmd_.delay_ns);
      rcmd_.message.link_release_ns(dds::monotonic_ns());
      if (rcmd_.duplicate)
        rcmd_.message.status_flags(rcmd_.message.status_flags() | amb::msg::kCommandDuplicate);
      command_out_.write(rcmd_.message);
      add_event(1, rcmd_.message.from_step(), rcmd_.delay_ns, rcmd_.duplicate);
      ++pacing_.released;
    }
    // Events wait while another release is about to fall due (they take longer than the data).
    const std::int64_t next_due = std::min(rt_up_->next_release_ns(), rt_dn_->next_release_ns());
    if (!pacer_.should_spin(dds::monotonic_ns(), next_due)) flush_events();
  } else if (n_pending_ > 0) {
    flush_events();
  }
  if (now >= next_stats_ns_) {
    flush_events();
    snapshot_stats();
    next_stats_ns_ += kStatsPeriod_ns;
  }
  // Done when the last sample has gone through and the line has been empty for a while.
  if (final_sensor_released_ && rt_up_->in_flight() == 0 && rt_dn_->in_flight() == 0) {
    flush_events();
    if (quiet_since_ == 0) quiet_since_ = now;
    if (now - quiet_since_ > 200000000LL) return false;
  } else {
    quiet_since_ = 0;
  }
  return true;
}

}  // namespace amb::linkemu
