#include "subsea_rig/rig_app.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include <cmath>

#include "core/hardware/rig_backend.hpp"
#include "core/dds/convert.hpp"
#include "core/dds/placement.hpp"

namespace amb::rig {

namespace {
constexpr auto kCommandTimeout = std::chrono::seconds(20);
constexpr auto kHousekeepingPeriod = std::chrono::milliseconds(100);
}  // namespace

RigApp::RigApp(const experiment::Experiment& e, const std::string& partition) : e_(e) {
  spdlog::info("amb-rig: placement: {}", dds::place_process(e_, "rig"));
  plant_ = hardware::make_rig_backend(e_);
  dp_ = std::make_unique<dds::Participant>(
      dds::participant_options(e_, e_.dds.subsea_domain, "amb-rig", partition));
  if (e_.dds.security_dir.empty())
    spdlog::warn(
        "amb-rig: DDS Security off (no [dds] security_dir): commands are unauthenticated, any "
        "participant in domain {} can command this rig",
        e_.dds.subsea_domain);
  const std::string control = dds::control_profile(e_.mode);
  sensor_ = std::make_unique<dds::ControlWriter<amb::msg::SensorSamplePubSubType>>(*dp_, dds::kSensorTopic,
                                                                                   e_.mode);
  command_ =
      std::make_unique<dds::Reader<amb::msg::ActuatorCommandPubSubType>>(*dp_, dds::kCommandTopic, control);
  log_ = std::make_unique<dds::LogPath<amb::msg::RigLogBatchPubSubType>>(*dp_, dds::kRigLogTopic, e_.rig_id,
                                                                         e_.mode);
  status_ = std::make_unique<dds::Writer<amb::msg::RigStatusPubSubType>>(*dp_, dds::kRigStatusTopic, "log");
  life_ = std::make_unique<dds::ProcessLifecycle>("rig", e_.rig_id, *dp_);
  loop_ = std::make_unique<RigLoop>(e_, *plant_, *sensor_, *command_, log_->batcher());
  status_msg_.rig_id(e_.rig_id);
}

void RigApp::publish_status(std::uint32_t state) {
  RigCounters c;
  loop_->counters_box().read(c);
  status_msg_.step(static_cast<std::uint64_t>(c.step));
  status_msg_.state(state);
  status_msg_.late_commands(c.late_commands);
  status_msg_.missing_commands(c.missing_commands);
  status_msg_.on_time_steps(c.on_time_steps);
  status_msg_.rejected_commands(c.rejected_commands);
  loop_->timing_box().read(*timing_);
  dds::to_msg(summarize(*timing_), status_msg_.timing());
  status_msg_.held_commands(c.held_commands);
  status_msg_.touchdown_events(c.touchdown_events);
  status_msg_.max_step_compute_s(c.max_step_compute_s);
  status_msg_.rig_mode(c.rig_mode);
  status_msg_.watchdog_trips(c.safety.watchdog_trips);
  status_msg_.fallback_steps(c.safety.fallback_steps);
  status_msg_.handovers(c.safety.handovers);
  status_msg_.invalid_commands(c.invalid_commands);
  status_msg_.forecast_steps(c.forecast_steps);
  status_msg_.landing_phase(c.landing_phase);
  status_msg_.landing_reason(c.landing_reason);
  status_msg_.landing_steps(c.safety.landing_steps);
  status_msg_.landing_peak_contact_force_N(c.landing_peak_contact_force_N);
  status_msg_.landing_contacts(c.landing_contacts);
  const std::uint64_t lost = command_->liveliness_lost();
  if (lost > status_msg_.command_liveliness_lost())
    spdlog::warn("amb-rig: DDS declared the command writer not alive ({} time(s) in all; {} alive now): "
                 "amb-link is gone or its host is stalled",
                 lost, command_->writers_alive());
  status_msg_.command_liveliness_lost(lost);
  status_msg_.command_writers_alive(static_cast<std::uint32_t>(command_->writers_alive()));
  status_->write(status_msg_);
}

int RigApp::run() {
  // Ready once the reader of our samples (the link) is matched, the link sends commands and the monitor
  // reads our log batches: a sample written before a reader matched would be lost to it.
  const bool matched = life_->discover(
      [&] { return sensor_->matched() >= 1 && command_->matched() >= 1 && log_->writer().matched() >= 1; },
      [&] {
        return "sensor readers " + std::to_string(sensor_->matched()) + ", command writers " +
               std::to_string(command_->matched()) + ", log readers " +
               std::to_string(log_->writer().matched());
      });
  if (!matched) return 1;
  life_->ready();
  spdlog::info("amb-rig: {} backend ready, {} steps of {:.6g} s, mode {}", plant_->info().rig, e_.steps,
               e_.sample_time_s, e_.mode);
  if (!life_->wait_start()) return 1;
  int rc = 0;
  {
    // The 10 Hz side: status from the loop's counters, amb-run's STOP.
    dds::Housekeeping hk(kHousekeepingPeriod, [this] {
      life_->poll_control();
      publish_status(amb::msg::kStateRunning);
      // Lockstep loses no log batch: with the monitor gone (or too slow) the loop waits, and says so.
      const bool waiting = log_->waiting_for_reader();
      if (waiting && !said_waiting_)
        spdlog::warn("amb-rig: waiting for the monitor to take the log batches (a lockstep log must be whole; "
                     "is amb-monitor running?)");
      if (!waiting && said_waiting_) spdlog::info("amb-rig: the monitor takes the log batches again");
      said_waiting_ = waiting;
    });
    hk.start();
    rc = e_.mode == "lockstep" ? run_lockstep() : run_realtime();
    // Outputs to zero and the amplifier off at the end of every run, whatever ended it.
    plant_->zero_outputs();
    hk.stop();
  }
  if (!e_.hardware.simulated()) report_hardware();
  if (e_.mode != "lockstep") log_trailing_commands();
  // The partial last batch, then let the monitor acknowledge every batch before we say we are done.
  sensor_->drain(std::chrono::seconds(10));
  log_->finish("amb-rig");
  publish_status(rc == 0 ? amb::msg::kStateDone : amb::msg::kStateFailed);
  log_->writer().wait_acknowledged(std::chrono::seconds(30));
  status_->wait_acknowledged(std::chrono::seconds(5));
  life_->done(rc, static_cast<std::uint64_t>(loop_->counters().step));
  life_->linger();
  return rc;
}

int RigApp::run_lockstep() {
  for (std::int64_t k = 0; k < e_.steps; ++k) {
    if (!loop_->publish_sample(k)) {
      spdlog::error("amb-rig: sensor write failed at step {}", k);
      return 1;
    }
    // Wait for the command that applies at step k.
    const auto deadline = std::chrono::steady_clock::now() + kCommandTimeout;
    for (;;) {
      const RigLoop::Take t = loop_->take_command_for(k);
      if (t == RigLoop::Take::kHave) break;
      if (t == RigLoop::Take::kOutOfOrder) {
        spdlog::error("amb-rig: command for step {} arrived while waiting for step {}",
                      loop_->out_of_order_step(), k);
        return 1;
      }
      if (dds::stop_requested().load()) {
        spdlog::warn("amb-rig: stopped at step {}", k);
        land(k, safety::LandingReason::kSignal);
        return 1;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        spdlog::error("amb-rig: no command for step {} within {} s (is amb-link running?)", k,
                      std::chrono::duration_cast<std::chrono::seconds>(kCommandTimeout).count());
        return 1;
      }
      command_->wait(std::chrono::milliseconds(100));
    }
    if (const RigStep st = loop_->apply_and_step(k); st != RigStep::kOk) {
      if (st == RigStep::kBackendFault) return safe_stop(k);
      spdlog::error("amb-rig: plant step {} failed: {}", k, plant_->last_error());
      return 1;
    }
  }
  return land(e_.steps, safety::LandingReason::kEndOfRun) ? 0 : 1;
}

bool RigApp::land(std::int64_t k0, safety::LandingReason why) {
  if (!e_.landing.enabled) return true;
  loop_->request_landing(why);  // ignored if a landing is on already (it goes on)
  const std::int64_t limit = k0 + safety::max_landing_steps(e_);
  const bool paced = e_.mode == "realtime";
  const std::int64_t period_ns = std::llround(e_.sample_time_s * 1e9);
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const std::int64_t epoch = static_cast<std::int64_t>(next.tv_sec) * 1000000000LL + next.tv_nsec + period_ns;
  std::int64_t k = k0;
  for (; k < limit && !loop_->landed(); ++k) {
    if (paced) {  // the landing keeps the sample rate: it runs on the rig's own clock
      const std::int64_t deadline = epoch + (k - k0) * period_ns;
      next.tv_sec = deadline / 1000000000LL;
      next.tv_nsec = deadline % 1000000000LL;
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    }
    if (loop_->landing_step(k) != RigStep::kOk) {
      spdlog::error("amb-rig: plant step {} failed during the landing: {}", k, plant_->last_error());
      return false;
    }
  }
  const RigCounters& c = loop_->counters();
  if (!loop_->landed()) {
    spdlog::error("amb-rig: the landing did not finish within {} steps", limit - k0);
    return false;
  }
  spdlog::info(
      "amb-rig: landed ({}): {} steps from step {}, peak contact force {:.1f} {}, {} contacts during the "
      "landing",
      safety::to_string(static_cast<safety::LandingReason>(c.landing_reason)), c.safety.landing_steps,
      loop_->supervisor().landing_start_step(), c.landing_peak_contact_force_N,
      plant_->info().rig == "beam" ? "N m" : "N", c.landing_contacts);
  return true;
}

int RigApp::safe_stop(std::int64_t k) {
  // The simplest safe state that works on hardware today: outputs to zero at once and the run ends.
  plant_->zero_outputs();
  spdlog::error("amb-rig: hardware fault at step {}: {}; outputs zeroed, amplifier disabled, run stopped", k,
                plant_->health().fault_reason);
  return 1;
}

void RigApp::report_hardware() {
  const plant::BackendHealth& h = plant_->health();
  spdlog::info(
      "amb-rig: hardware {}: {} sensor frames ok, {} missing, {} late, {} out of sequence, {} duplicated, {} CRC "
      "failed, {} malformed; the board refused {} command frames; fault {}",
      e_.hardware.kind, h.frames_ok, h.missing, h.late, h.out_of_sequence, h.duplicated, h.crc_failed, h.malformed,
      h.board_bad_frames, h.fault ? h.fault_reason : "none");
  if (const LatencyHistogram* x = plant_->exchange_times(); x != nullptr && x->count() > 0)
    spdlog::info("amb-rig: hardware exchange (command sent to sensor frame received) over {} samples: p50 {:.1f} us, "
                 "p99 {:.1f} us, max {:.1f} us",
                 x->count(), 1e-3 * static_cast<double>(x->quantile_ns(0.5)),
                 1e-3 * static_cast<double>(x->quantile_ns(0.99)), 1e-3 * static_cast<double>(x->max_ns()));
  // One line for scripts (tests/integration/hardware_test.sh).
  spdlog::info(
      "amb-rig: hardware health {{\"frames_ok\": {}, \"missing\": {}, \"late\": {}, \"out_of_sequence\": {}, "
      "\"duplicated\": {}, \"crc_failed\": {}, \"malformed\": {}, \"board_bad_frames\": {}, \"fault\": {}, "
      "\"exchange_p50_s\": {:.3e}, \"exchange_p99_s\": {:.3e}}}",
      h.frames_ok, h.missing, h.late, h.out_of_sequence, h.duplicated, h.crc_failed, h.malformed, h.board_bad_frames,
      h.fault ? "true" : "false",
      plant_->exchange_times() ? 1e-9 * static_cast<double>(plant_->exchange_times()->quantile_ns(0.5)) : 0.0,
      plant_->exchange_times() ? 1e-9 * static_cast<double>(plant_->exchange_times()->quantile_ns(0.99)) : 0.0);
}

void RigApp::log_trailing_commands() {
  // The answers to the last samples are up to a loop delay behind them; then the line goes quiet.
  const auto quiet = std::chrono::milliseconds(200);
  const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(2) +
                     std::chrono::nanoseconds(std::llround(e_.loop_steps * e_.sample_time_s * 1e9));
  auto last = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - last < quiet && std::chrono::steady_clock::now() < limit &&
         !dds::stop_requested().load()) {
    command_->wait(std::chrono::milliseconds(20));
    if (loop_->take_trailing_commands() > 0) last = std::chrono::steady_clock::now();
  }
}

int RigApp::run_realtime() {
  spdlog::info("amb-rig: loop scheduling {}", dds::enter_loop_priority(e_, "rig"));
  const std::int64_t period_ns = std::llround(e_.sample_time_s * 1e9);
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  std::int64_t epoch = static_cast<std::int64_t>(next.tv_sec) * 1000000000LL + next.tv_nsec + 2 * period_ns;
  // A loop more than a period behind its schedule does not run its steps back to back to catch up: at
  // SCHED_FIFO that would starve every thread below it on its CPU (its own Fast DDS receptions, the
  // controller beside it), the commands would stop and a lost rotor would make the steps dearer still.
  // The schedule slips instead (the step counts as behind schedule; the slips are counted and reported).
  std::uint64_t slips = 0;
  std::int64_t slipped_ns = 0;
  for (std::int64_t k = 0; k < e_.steps; ++k) {
    const std::int64_t deadline = epoch + k * period_ns;
    next.tv_sec = deadline / 1000000000LL;
    next.tv_nsec = deadline % 1000000000LL;
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    if (const RigStep st = loop_->realtime_step(k, deadline); st != RigStep::kOk) {
      if (st == RigStep::kBackendFault) return safe_stop(k);
      spdlog::error("amb-rig: plant step {} failed: {}", k, plant_->last_error());
      return 1;
    }
    if (dds::stop_requested().load()) {
      spdlog::warn("amb-rig: stopped at step {}: landing", k);
      land(k + 1, safety::LandingReason::kSignal);
      return 1;
    }
    const std::int64_t now = dds::monotonic_ns(), next_deadline = epoch + (k + 1) * period_ns;
    if (now > next_deadline + period_ns) {  // the next step one period from now: the others get a turn
      epoch += now + period_ns - next_deadline;
      slipped_ns += now + period_ns - next_deadline;
      ++slips;
    }
  }
  if (slips > 0)
    spdlog::warn(
        "amb-rig: the schedule slipped {} times by {:.3f} s in all (the host did not keep {:.0f} Hz)", slips,
        1e-9 * static_cast<double>(slipped_ns), 1.0 / e_.sample_time_s);
  loop_->publish_timing();
  const RigCounters& c = loop_->counters();
  const LoopTimingSummary t = summarize(loop_->timing());
  spdlog::info(
      "amb-rig: realtime run done: {} of {} steps on time (the command designed for them), {} missing, {} "
      "commands late, {} rejected; {} steps behind schedule; wake-up late p50 {:.1f} us, p99 {:.1f} us, max "
      "{:.1f} us; step cost p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us",
      c.on_time_steps, e_.steps, c.missing_commands, c.late_commands, c.rejected_commands, c.late_steps,
      1e6 * t.wake_p50_s, 1e6 * t.wake_p99_s, 1e6 * t.wake_max_s, 1e6 * t.cost_p50_s, 1e6 * t.cost_p99_s,
      1e6 * t.cost_max_s);
  return land(e_.steps, safety::LandingReason::kEndOfRun) ? 0 : 1;
}

}  // namespace amb::rig
