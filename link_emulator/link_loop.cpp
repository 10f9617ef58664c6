#include "link_emulator/link_loop.hpp"

#include <errno.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "core/dds/app.hpp"
#include "core/dds/convert.hpp"

namespace amb::linkemu {

namespace {

constexpr std::int64_t kStatsPeriod_ns = 100000000LL;
static_assert(kNothingDue == link::kNever, "the backstop's plan and the delay lines mean the same by it");

eprosima::fastrtps::Duration_t duration_from_ns(std::int64_t ns) noexcept {
  ns = std::max<std::int64_t>(0, ns);
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(ns / 1000000000LL),
                                        static_cast<std::uint32_t>(ns % 1000000000LL));
}

timespec timespec_from_ns(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ts;
}

std::int64_t compensation(const HopLatencyEstimator& app, const HopLatencyEstimator& rx) noexcept {
  return app.estimate_ns() > 0 ? app.estimate_ns() : rx.estimate_ns();
}

// How many arrivals a ring holds between two release passes: 4096 samples is 340 ms at
// 12 kHz, longer than the kernel's real-time throttling (50 ms a second) keeps a thread off the CPU.
constexpr std::size_t kRingCapacity = 4096;

}  // namespace

LinkLoop::LinkLoop(const experiment::Experiment& e, SensorReader& sensor_in, SensorWriter& sensor_out,
                   CommandReader& command_in, CommandWriter& command_out, Log& log)
    : e_(e),
      sensor_in_(sensor_in),
      sensor_out_(sensor_out),
      command_in_(command_in),
      command_out_(command_out),
      log_(log) {
  active_.reserve(4);
  event_.rig_id(e_.rig_id);
  stats_every_ = std::max<std::int64_t>(1, std::llround(0.1 / e_.sample_time_s));
  if (e_.mode == "lockstep") {
    lockstep_ = std::make_unique<link::LockstepLink>(e_.link, e_.sample_time_s, e_.min_loop_steps,
                                                     e_.rig_info.command_channels.size());
    snapshot_.configured_delay_s = {e_.uplink_steps * e_.sample_time_s, e_.downlink_steps * e_.sample_time_s};
    // Only lockstep waits on the readers: in realtime a wait set attached to them would be signalled (a
    // mutex and a condition variable) on every arrival for nobody.
    ws_.attach_condition(sensor_in_.condition());
    ws_.attach_condition(command_in_.condition());
  } else {
    rt_up_ = std::make_unique<link::RealtimeChannel<amb::msg::SensorSample>>(
        link::make_realtime_channel<amb::msg::SensorSample>(e_.link, link::Direction::kUplink));
    rt_dn_ = std::make_unique<link::RealtimeChannel<amb::msg::ActuatorCommand>>(
        link::make_realtime_channel<amb::msg::ActuatorCommand>(e_.link, link::Direction::kDownlink));
    snapshot_.configured_delay_s = {rt_up_->direction().nominal_delay_s(),
                                    rt_dn_->direction().nominal_delay_s()};
    compensate_ = e_.link.realtime.time_base == link::TimeBase::kSourceStamp;
    rx_up_ = std::make_unique<Reception<amb::msg::SensorSample>>(*rt_up_, wake_, *this, compensate_,
                                                                 kRingCapacity);
    rx_dn_ = std::make_unique<Reception<amb::msg::ActuatorCommand>>(*rt_dn_, wake_, *this, compensate_,
                                                                    kRingCapacity);
    period_ns_ = std::llround(e_.sample_time_s * 1e9);
    carry_max_interval_ns_ = std::llround(e_.link.realtime.carry_max_interval_s * 1e9);
  }
}

LinkLoop::~LinkLoop() {
  realtime_stop();
  if (lockstep_) {
    ws_.detach_condition(sensor_in_.condition());
    ws_.detach_condition(command_in_.condition());
  }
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

// --- realtime: reception ------------------------------------------------------------------------------

template <typename Msg>
Reception<Msg>::Reception(link::RealtimeChannel<Msg>& channel, ReleaseWake& wake, LinkLoop& loop,
                          bool compensate, std::size_t ring_capacity)
    : channel_(channel), wake_(wake), loop_(loop), compensate_(compensate), ring_(ring_capacity) {}

template <typename Msg>
void Reception<Msg>::attach(eprosima::fastdds::dds::DataReader* reader) {
  reader_ = reader;
  previous_ = const_cast<eprosima::fastdds::dds::DataReaderListener*>(reader->get_listener());
  // What arrived before is taken here, before the listener exists, so that the ring has one producer at a
  // time; a sample that arrives in between is taken by the next callback.
  take_all(reader, dds::monotonic_ns());
  enabled_.store(true);
  eprosima::fastdds::dds::StatusMask mask = eprosima::fastdds::dds::StatusMask::data_available();
  mask << eprosima::fastdds::dds::StatusMask::subscription_matched();
  reader->set_listener(this, mask);
}

template <typename Msg>
void Reception<Msg>::detach() {
  if (reader_ == nullptr) return;
  enabled_.store(false);
  reader_->set_listener(previous_, eprosima::fastdds::dds::StatusMask::subscription_matched());
  while (in_callback_.load() != 0) std::this_thread::yield();
  reader_ = nullptr;
}

template <typename Msg>
void Reception<Msg>::on_subscription_matched(eprosima::fastdds::dds::DataReader* reader,
                                             const eprosima::fastdds::dds::SubscriptionMatchedStatus& s) {
  if (previous_ != nullptr) previous_->on_subscription_matched(reader, s);
}

template <typename Msg>
void Reception<Msg>::on_data_available(eprosima::fastdds::dds::DataReader* reader) {
  in_callback_.fetch_add(1);
  if (enabled_.load(std::memory_order_relaxed)) {
    const std::size_t before = probe_ != nullptr ? probe_() : 0;
    const std::int64_t now = dds::monotonic_ns();
    take_all(reader, now);
    if (previous_callback_ns_ != 0) {
      callback_gap_.add(now - previous_callback_ns_);
      callback_interval_ns_.store(callback_gap_.estimate_ns(), std::memory_order_relaxed);
    }
    previous_callback_ns_ = now;
    last_callback_ns_.store(now, std::memory_order_relaxed);
    loop_.release_on_arrival();
    if (probe_ != nullptr) allocations_.fetch_add(probe_() - before, std::memory_order_relaxed);
    callbacks_.fetch_add(1, std::memory_order_relaxed);
  }
  in_callback_.fetch_sub(1);
}

// Takes every sample the reader holds. The arrival is Fast DDS's reception stamp (CLOCK_REALTIME, moved
// to CLOCK_MONOTONIC), or now if the stamp is implausible. With time_base = "source_stamp" the sample is
// released early by the median latency of one DDS hop up to the application (the sender's stamp to this
// callback; only the first sample of a callback gives a clean one, the others waited behind it): the hop
// from the link to the receiver is the same kind of hop, so the delay from the sender's stamp to the
// receiver taking the sample is the configured one.
template <typename Msg>
void Reception<Msg>::take_all(eprosima::fastdds::dds::DataReader* reader, std::int64_t now) noexcept {
  eprosima::fastdds::dds::SampleInfo info;
  const std::int64_t offset = dds::realtime_minus_monotonic_ns();
  bool first = true;
  while (reader->take_next_sample(&arrival_.message, &info) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const std::int64_t received = info.reception_timestamp.to_ns() - offset;
    const std::int64_t arrival = (received <= now && now - received < 100000000LL) ? received : now;
    const std::int64_t stamp = arrival_.message.stamp_ns();
    hop_rx_.add(arrival - stamp);
    if (first) hop_app_.add(now - stamp);
    first = false;
    arrival_.decision = channel_.decide(arrival, compensate_ ? stamp - hop_compensation_ns() : stamp);
    if (arrival_.decision.result != link::ScheduleResult::kScheduled) continue;
    if (!ring_.push(arrival_)) channel_.stats().on_dropped_overflow();
  }
}

template <typename Msg>
std::int64_t Reception<Msg>::hop_compensation_ns() const noexcept {
  return compensation(hop_app_, hop_rx_);
}

template class Reception<amb::msg::SensorSample>;
template class Reception<amb::msg::ActuatorCommand>;

// --- realtime: release ---------------------------------------------------------------------------------

void LinkLoop::realtime_start(std::int64_t epoch_ns) {
  rt_up_->start(epoch_ns);
  rt_dn_->start(epoch_ns);
  next_stats_ns_ = epoch_ns + kStatsPeriod_ns;
  next_stats_at_ns_.store(next_stats_ns_);
  finished_.store(false);
  rx_up_->attach(sensor_in_.get());
  rx_dn_->attach(command_in_.get());
  listening_ = true;
}

void LinkLoop::realtime_stop() {
  if (!listening_) return;
  rx_up_->detach();
  rx_dn_->detach();
  listening_ = false;
}

std::int64_t LinkLoop::hop_compensation_ns(int d) const noexcept {
  return d == 0 ? rx_up_->hop_compensation_ns() : rx_dn_->hop_compensation_ns();
}
std::int64_t LinkLoop::hop_reception_ns(int d) const noexcept {
  return d == 0 ? rx_up_->hop_reception_ns() : rx_dn_->hop_reception_ns();
}

void LinkLoop::set_reception_allocation_probe(std::size_t (*thread_allocations)() noexcept) noexcept {
  rx_up_->set_allocation_probe(thread_allocations);
  rx_dn_->set_allocation_probe(thread_allocations);
}
std::size_t LinkLoop::reception_allocations() const noexcept {
  return rx_up_->allocations() + rx_dn_->allocations();
}
std::uint64_t LinkLoop::reception_callbacks() const noexcept {
  return rx_up_->callbacks() + rx_dn_->callbacks();
}

void LinkLoop::add_event(std::uint32_t direction, std::uint64_t step, std::int64_t delay_ns,
                         bool duplicate) noexcept {
  if (n_pending_ == pending_.size()) flush_events();
  pending_[n_pending_++] = PendingEvent{direction, step, delay_ns, duplicate};
}

void LinkLoop::flush_events() noexcept {
  for (std::size_t i = 0; i < n_pending_; ++i) {
    const PendingEvent& p = pending_[i];
    log_event(p.direction, p.step, link::HopFate{true, p.duplicate, 0, p.delay_ns});
  }
  n_pending_ = 0;
  log_.flush_due(dds::monotonic_ns());
}

// The backstop's sleep (plan_backstop). It plans from the next due time the last pass published, then
// publishes the threshold a pass posts below and reads that due time again: a pass publishes its due time
// before it reads the threshold (all sequentially consistent), so either the backstop sees the new due
// time and plans again, or the pass sees the threshold and posts if its due time is before it: no wake-up
// is lost, and at most one is spurious. A timed sleep ends late by the host's wake-up latency, so it is
// asked to end that much early (the median of the recent timed wakes, at most half a sample): the median
// timed release is then on time, without a spin.
void LinkLoop::sleep_to_backstop_deadline() noexcept {
  BackstopPlan plan;
  std::int64_t now = 0;
  for (int attempt = 0;; ++attempt) {
    now = dds::monotonic_ns();
    const bool carried = carries(rx_up_->carrier(), now, carry_max_interval_ns_) ||
                         carries(rx_dn_->carrier(), now, carry_max_interval_ns_);
    const std::int64_t due = next_due_ns_.load(std::memory_order_seq_cst);
    plan = plan_backstop(now, due, next_stats_at_ns_.load(std::memory_order_relaxed), carried,
                         lead_ns_.load(std::memory_order_relaxed), kBackstopGrace_ns);
    wake_.sleeping_until_ns.store(plan.post_before_ns, std::memory_order_seq_cst);
    // A due time that moved is planned again (a few times: the passes on arrival may keep moving it).
    if (next_due_ns_.load(std::memory_order_seq_cst) == due || attempt == 3) break;
  }
  const timespec ts = timespec_from_ns(plan.deadline_ns);
  ++pacing_.waits;
  if (plan.carried) ++pacing_.carried_waits;
  while (true) {
    if (sem_clockwait(&wake_.semaphore, CLOCK_MONOTONIC, &ts) == 0) {
      ++pacing_.data_wakes;
      break;
    }
    if (errno == ETIMEDOUT) {
      if (plan.deadline_ns > now) wake_latency_.add(dds::monotonic_ns() - plan.deadline_ns);
      lead_ns_.store(std::min(wake_latency_.estimate_ns(), period_ns_ / 2), std::memory_order_relaxed);
      break;
    }
    if (errno != EINTR) break;
  }
  wake_.sleeping_until_ns.store(ReleaseWake::kAwake, std::memory_order_seq_cst);
}

void LinkLoop::release_on_arrival() noexcept { run_passes(kOnArrival); }

// The release side's try-lock. A thread leaves its request, then tries the flag: the winner clears the
// request, makes a pass and lets go, then looks at the request again; a loser just returns. All four are
// sequentially consistent, so a request left while the winner worked is seen by the winner after it let
// go (or the requester wins the flag itself): every arrival is followed by a pass that saw it. A few rounds
// at most, so that a thread is never held long by the others' arrivals; what is left then goes with the
// next arrival or the backstop.
void LinkLoop::run_passes(Path path) noexcept {
  constexpr int kMaxRounds = 4;
  pass_requested_.store(true, std::memory_order_seq_cst);
  for (int round = 0; round < kMaxRounds && pass_requested_.load(std::memory_order_seq_cst); ++round) {
    if (releasing_.test_and_set(std::memory_order_seq_cst)) {
      handed_over_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    pass_requested_.store(false, std::memory_order_seq_cst);
    release_pass(path);
    releasing_.clear(std::memory_order_seq_cst);
  }
}

// One release pass, under the try-lock: moves what the receptions handed over into the delay lines,
// writes everything due by plan_release (data first, both directions), then logs the events and records
// the pass (wake = the first write minus the earliest due time written, an early write counting as 0;
// cost = the pass), takes the 100 ms statistics snapshot when it is due, publishes the next due time for
// the backstop and notes the end of the run.
void LinkLoop::release_pass(Path path) noexcept {
  const std::int64_t woke = dds::monotonic_ns();
  while (rx_up_->pop(arrival_up_)) rt_up_->enqueue(arrival_up_.message, arrival_up_.decision);
  while (rx_dn_->pop(arrival_dn_)) rt_dn_->enqueue(arrival_dn_.message, arrival_dn_.decision);
  const std::int64_t now = dds::monotonic_ns();
  const ReleasePlan plan = plan_release(now, {rx_up_->carrier(), rx_dn_->carrier()}, carry_max_interval_ns_,
                                        lead_ns_.load(std::memory_order_relaxed));
  std::int64_t first_write = 0, first_due = 0;
  std::uint64_t late = 0, released = 0;
  auto account = [&](std::int64_t written, std::int64_t due) {
    if (first_write == 0) {
      first_write = written;
      first_due = due;
    }
    if (written - due > period_ns_) ++late;
    ++released;
  };
  while (rt_up_->pop_due(plan.release_until_ns, rs_)) {
    const std::int64_t w = dds::monotonic_ns();
    rs_.message.link_delay_ns(rs_.delay_ns);
    rs_.message.link_release_ns(w);
    sensor_out_.write(rs_.message);
    add_event(0, rs_.message.step(), rs_.delay_ns, rs_.duplicate);
    if ((rs_.message.status_flags() & amb::msg::kSensorFinal) != 0) final_sensor_released_ = true;
    account(w, rs_.release_ns);
  }
  while (rt_dn_->pop_due(plan.release_until_ns, rcmd_)) {
    const std::int64_t w = dds::monotonic_ns();
    rcmd_.message.link_delay_ns(rcmd_.delay_ns);
    rcmd_.message.link_release_ns(w);
    if (rcmd_.duplicate)
      rcmd_.message.status_flags(rcmd_.message.status_flags() | amb::msg::kCommandDuplicate);
    command_out_.write(rcmd_.message);
    add_event(1, rcmd_.message.from_step(), rcmd_.delay_ns, rcmd_.duplicate);
    account(w, rcmd_.release_ns);
  }
  if (released != 0) {
    flush_events();
    const std::int64_t cost = dds::monotonic_ns() - woke;
    for (LoopTimingHistograms* t : {&snapshot_.timing, &path_timing_[path]}) {
      t->wake.record(first_write - first_due);
      t->cost.record(cost);
      t->behind_schedule += late;
      ++t->iterations;
    }
    pacing_.released += released;
    pacing_.released_by[path] += released;
    ++pacing_.passes_by[path];
  }
  const std::int64_t after = dds::monotonic_ns();
  if (after >= next_stats_ns_) {
    snapshot_stats();
    next_stats_ns_ += kStatsPeriod_ns;
    if (next_stats_ns_ <= after) next_stats_ns_ = after + kStatsPeriod_ns;
    next_stats_at_ns_.store(next_stats_ns_, std::memory_order_relaxed);
  }
  const std::int64_t next_due = std::min(rt_up_->next_release_ns(), rt_dn_->next_release_ns());
  next_due_ns_.store(next_due, std::memory_order_seq_cst);
  if (path == kOnArrival && next_due != kNothingDue) wake_.on_due(next_due);
  // Done when the last sample has gone through and the line has been empty for a while.
  if (final_sensor_released_ && rt_up_->in_flight() == 0 && rt_dn_->in_flight() == 0 && rx_up_->empty() &&
      rx_dn_->empty()) {
    if (quiet_since_ == 0) quiet_since_ = after;
    if (after - quiet_since_ > 200000000LL) finished_.store(true, std::memory_order_release);
  } else {
    quiet_since_ = 0;
  }
}

bool LinkLoop::realtime_iteration() noexcept {
  sleep_to_backstop_deadline();
  run_passes(kBackstop);
  return !finished_.load(std::memory_order_acquire);
}

}  // namespace amb::linkemu
