#include "subsea_rig/rig_app.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include <cmath>

#include "core/sim/msg_convert.hpp"
#include "core/sim/records.hpp"

namespace amb::rig {

namespace {
constexpr auto kDiscoveryTimeout = std::chrono::seconds(30);
constexpr auto kCommandTimeout = std::chrono::seconds(20);
}  // namespace

RigApp::RigApp(const sim::Experiment& e, const std::string& partition) : e_(e) {
  plant_ = sim::make_plant(e_);
  dds::ParticipantOptions o;
  o.domain = e_.dds.subsea_domain;
  o.qos_file = e_.dds.qos_file;
  o.name = "amb-rig";
  o.partition = partition.empty() ? e_.dds.partition : partition;
  o.initial_peers = e_.dds.initial_peers;
  o.discovery_server = e_.dds.discovery_server;
  dp_ = std::make_unique<dds::Participant>(o);
  const std::string control = dds::control_profile(e_.mode);
  sensor_ = std::make_unique<dds::Writer<amb::msg::SensorSamplePubSubType>>(*dp_, dds::kSensorTopic, control);
  command_ =
      std::make_unique<dds::Reader<amb::msg::ActuatorCommandPubSubType>>(*dp_, dds::kCommandTopic, control);
  log_ = std::make_unique<dds::LogPath<amb::msg::RigLogBatchPubSubType>>(*dp_, dds::kRigLogTopic, e_.rig_id,
                                                                         e_.mode);
  status_ = std::make_unique<dds::Writer<amb::msg::RigStatusPubSubType>>(*dp_, dds::kRigStatusTopic, "log");
  announcer_ = std::make_unique<dds::ProcessAnnouncer>("rig", e_.rig_id, *dp_);
  control_ = std::make_unique<dds::ControlListener>(*dp_, e_.rig_id);
  status_msg_.rig_id(e_.rig_id);
}

void RigApp::publish_status(std::uint32_t state) {
  status_msg_.state(state);
  status_msg_.max_step_compute_s(max_step_s_);
  status_->write(status_msg_);
}

int RigApp::run() {
  announcer_->announce(amb::msg::kStateStarting);
  // Ready once the reader of our samples (the link) is matched, the link sends commands and the monitor
  // reads our log batches: a sample written before a reader matched would be lost to it.
  const bool matched = sensor_->wait_matched(1, kDiscoveryTimeout) &&
                       command_->wait_matched(1, kDiscoveryTimeout) &&
                       log_->writer().wait_matched(1, kDiscoveryTimeout);
  if (!matched) {
    announcer_->announce(amb::msg::kStateFailed, 0, "discovery timed out");
    spdlog::error("amb-rig: discovery timed out (sensor readers {}, command writers {}, log readers {})",
                  sensor_->matched(), command_->matched(), log_->writer().matched());
    return 1;
  }
  announcer_->announce(amb::msg::kStateReady);
  spdlog::info("amb-rig: {} backend ready, {} steps of {:.6g} s, mode {}", plant_->info().rig, e_.steps,
               e_.sample_time_s, e_.mode);
  if (!control_->wait_start(std::chrono::seconds(60))) {
    spdlog::error("amb-rig: no START from amb-run");
    announcer_->announce(amb::msg::kStateFailed, 0, "no start");
    return 1;
  }
  announcer_->announce(amb::msg::kStateRunning);
  const int rc = e_.mode == "lockstep" ? run_lockstep() : run_realtime();
  if (e_.mode != "lockstep") log_trailing_commands();
  // The partial last batch, then let the monitor acknowledge every batch before we say we are done.
  log_->finish("amb-rig");
  publish_status(rc == 0 ? amb::msg::kStateDone : amb::msg::kStateFailed);
  log_->writer().wait_acknowledged(std::chrono::seconds(30));
  status_->wait_acknowledged(std::chrono::seconds(5));
  announcer_->announce(rc == 0 ? amb::msg::kStateDone : amb::msg::kStateFailed, status_msg_.step());
  // Stay until amb-run says stop, so that late readers still see our state.
  while (!dds::stop_requested().load()) {
    control_->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return rc;
}

int RigApp::run_lockstep() {
  plant::Measurement m;
  plant::Truth truth;
  sim::RigCommand rc;
  amb::msg::SensorSample sm;
  amb::msg::ActuatorCommand cm;
  amb::msg::RigTruth tm;
  const std::int64_t status_every = std::max<std::int64_t>(1, std::llround(0.1 / e_.sample_time_s));
  std::uint64_t held = 0;
  auto log_command = [&] {
    log_->batcher().append<1>(dds::monotonic_ns(),
                              [&](amb::msg::RigLogBatch& b, std::size_t i) { b.command()[i] = cm; });
  };
  for (std::int64_t k = 0; k < e_.steps; ++k) {
    plant_->measure(m);
    const std::int64_t stamp = std::llround(static_cast<double>(k) * e_.sample_time_s * 1e9);
    monitor::SensorRecord sr = sim::to_sensor_record(m, e_.rig_id, stamp);
    if (k + 1 == e_.steps) sr.status_flags |= amb::msg::kSensorFinal;
    sim::to_msg(sr, sm);
    if (!sensor_->write(sm)) {
      spdlog::error("amb-rig: sensor write failed at step {}", k);
      return 1;
    }
    // Wait for the command that applies at step k.
    const auto deadline = std::chrono::steady_clock::now() + kCommandTimeout;
    bool have = false;
    while (!have) {
      while (command_->take(cm)) {
        log_command();
        if (static_cast<std::int64_t>(cm.apply_step()) == k) {
          sim::to_rig_command(cm, rc);
          have = true;
          break;
        }
        if (static_cast<std::int64_t>(cm.apply_step()) > k) {
          spdlog::error("amb-rig: command for step {} arrived while waiting for step {}", cm.apply_step(), k);
          return 1;
        }
      }
      if (have) break;
      if (dds::stop_requested().load()) {
        spdlog::warn("amb-rig: stopped at step {}", k);
        return 1;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        spdlog::error("amb-rig: no command for step {} within {} s (is amb-link running?)", k,
                      std::chrono::duration_cast<std::chrono::seconds>(kCommandTimeout).count());
        return 1;
      }
      command_->wait(std::chrono::milliseconds(100));
    }
    if ((rc.flags & amb::msg::kCommandLinkDropped) != 0) ++held;
    plant_->truth(truth);
    sim::to_msg(sim::to_truth_record(truth, m, rc, e_.rig_id, k), tm);
    const std::int64_t logged_at = dds::monotonic_ns();
    log_->batcher().append<0>(logged_at, [&](amb::msg::RigLogBatch& b, std::size_t i) {
      b.sensor()[i] = sm;
      b.truth()[i] = tm;
    });
    log_->batcher().flush_due(logged_at);
    const std::int64_t t0 = dds::monotonic_ns();
    const plant::StepStatus st = plant_->step(rc.command_V);
    max_step_s_ = std::max(max_step_s_, 1e-9 * static_cast<double>(dds::monotonic_ns() - t0));
    if (st != plant::StepStatus::kOk) {
      spdlog::error("amb-rig: plant step {} failed: {}", k, plant_->last_error());
      return 1;
    }
    if (k % status_every == 0) {
      status_msg_.step(static_cast<std::uint64_t>(k));
      status_msg_.held_commands(held);
      status_msg_.touchdown_events(truth.touchdown_events);
      publish_status(amb::msg::kStateRunning);
    }
  }
  status_msg_.step(static_cast<std::uint64_t>(e_.steps));
  status_msg_.held_commands(held);
  return 0;
}

void RigApp::log_trailing_commands() {
  // The answers to the last samples are up to a loop delay behind them; then the line goes quiet.
  const auto quiet = std::chrono::milliseconds(200);
  const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(2) +
                     std::chrono::nanoseconds(std::llround(e_.loop_steps * e_.sample_time_s * 1e9));
  auto last = std::chrono::steady_clock::now();
  amb::msg::ActuatorCommand cm;
  while (std::chrono::steady_clock::now() - last < quiet && std::chrono::steady_clock::now() < limit &&
         !dds::stop_requested().load()) {
    command_->wait(std::chrono::milliseconds(20));
    while (command_->take(cm)) {
      log_->batcher().append<1>(dds::monotonic_ns(),
                                [&](amb::msg::RigLogBatch& b, std::size_t i) { b.command()[i] = cm; });
      last = std::chrono::steady_clock::now();
    }
  }
}

int RigApp::run_realtime() {
  plant::Measurement m;
  plant::Truth truth;
  sim::RigCommand rc;
  rc.command_V.size = plant_->info().command_channels.size();
  amb::msg::SensorSample sm;
  amb::msg::ActuatorCommand cm;
  amb::msg::RigTruth tm;
  const std::int64_t period_ns = std::llround(e_.sample_time_s * 1e9);
  const std::int64_t status_every = std::max<std::int64_t>(1, std::llround(0.1 / e_.sample_time_s));
  std::uint64_t late = 0, missing = 0;
  std::int64_t last_applied_from = -1;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const std::int64_t epoch =
      static_cast<std::int64_t>(next.tv_sec) * 1000000000LL + next.tv_nsec + 2 * period_ns;
  for (std::int64_t k = 0; k < e_.steps; ++k) {
    const std::int64_t deadline = epoch + k * period_ns;
    next.tv_sec = deadline / 1000000000LL;
    next.tv_nsec = deadline % 1000000000LL;
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    if (dds::monotonic_ns() > deadline + period_ns) ++late;  // we are behind our own schedule
    // Newest command received before this step: zero-order hold.
    bool fresh = false;
    while (command_->take(cm)) {
      log_->batcher().append<1>(deadline,
                                [&](amb::msg::RigLogBatch& b, std::size_t i) { b.command()[i] = cm; });
      const std::int64_t from =
          cm.from_step() == sim::kNoCommand ? -1 : static_cast<std::int64_t>(cm.from_step());
      if (from > last_applied_from) {
        sim::to_rig_command(cm, rc);
        last_applied_from = from;
        fresh = true;
      }
    }
    if (!fresh && k > e_.loop_steps) ++missing;
    plant_->measure(m);
    monitor::SensorRecord sr = sim::to_sensor_record(m, e_.rig_id, dds::monotonic_ns());
    if (k + 1 == e_.steps) sr.status_flags |= amb::msg::kSensorFinal;
    sim::to_msg(sr, sm);
    sensor_->write(sm);
    plant_->truth(truth);
    rc.apply_step = k;
    sim::to_msg(sim::to_truth_record(truth, m, rc, e_.rig_id, k), tm);
    const std::int64_t logged_at = dds::monotonic_ns();
    log_->batcher().append<0>(logged_at, [&](amb::msg::RigLogBatch& b, std::size_t i) {
      b.sensor()[i] = sm;
      b.truth()[i] = tm;
    });
    log_->batcher().flush_due(logged_at);
    const std::int64_t t0 = dds::monotonic_ns();
    const plant::StepStatus st = plant_->step(rc.command_V);
    max_step_s_ = std::max(max_step_s_, 1e-9 * static_cast<double>(dds::monotonic_ns() - t0));
    if (st != plant::StepStatus::kOk) {
      spdlog::error("amb-rig: plant step {} failed: {}", k, plant_->last_error());
      return 1;
    }
    if (dds::stop_requested().load()) {
      spdlog::warn("amb-rig: stopped at step {}", k);
      return 1;
    }
    if (k % status_every == 0) {
      status_msg_.step(static_cast<std::uint64_t>(k));
      status_msg_.late_commands(late);
      status_msg_.missing_commands(missing);
      status_msg_.touchdown_events(truth.touchdown_events);
      publish_status(amb::msg::kStateRunning);
    }
  }
  status_msg_.step(static_cast<std::uint64_t>(e_.steps));
  status_msg_.late_commands(late);
  status_msg_.missing_commands(missing);
  spdlog::info("amb-rig: realtime run done: {} late steps, {} steps without a new command", late, missing);
  return 0;
}

}  // namespace amb::rig
