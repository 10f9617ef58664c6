#include "subsea_rig/rig_loop.hpp"

#include <algorithm>
#include <cmath>

#include "core/dds/app.hpp"
#include "core/dds/convert.hpp"

namespace amb::rig {

RigLoop::RigLoop(const experiment::Experiment& e, plant::PlantBackend& plant, SensorWriter& sensor,
                 CommandReader& commands, Log& log)
    : e_(e),
      plant_(plant),
      sensor_(sensor),
      commands_(commands),
      log_(log),
      sup_(e),
      playout_(static_cast<std::size_t>(experiment::kMaxPlayoutSteps)) {
  static_assert(kMaxForecastValues == amb::msg::kMaxForecastValues);
  rc_.command_V.size = plant_.info().command_channels.size();
  held_.command_V.size = rc_.command_V.size;
  period_ns_ = std::llround(e_.sample_time_s * 1e9);
  realtime_ = e_.mode == "realtime";
}

void RigLoop::log_command(std::int64_t now_ns) noexcept {
  log_.append<1>(now_ns, [this](amb::msg::RigLogBatch& b, std::size_t i) { b.command()[i] = cm_; });
}

bool RigLoop::accept_command() noexcept {
  dds::to_rig_command(cm_, incoming_);
  const double limit = e_.rig_info.command_limit_V;
  bool valid = safety::command_is_valid(incoming_.command_V, limit);
  const std::size_t channels = incoming_.command_V.size;
  Forecast& f = incoming_forecast_;
  f.from_step = incoming_.from_step;
  f.apply_step = incoming_.apply_step;
  f.flags = incoming_.flags;
  f.steps = channels == 0 ? 0
                          : static_cast<int>(std::min<std::size_t>(cm_.forecast_steps(),
                                                                   kMaxForecastValues / channels));
  f.count = static_cast<std::size_t>(f.steps) * channels;
  for (std::size_t i = 0; i < f.count; ++i) {
    const double v = cm_.forecast_V()[i];
    valid = valid && std::isfinite(v) && std::abs(v) <= limit;
    f.values[i] = v;
  }
  if (valid) return true;
  ++counters_.invalid_commands;
  return false;
}

void RigLoop::play_forecast(std::int64_t k) noexcept {
  const Forecast& f = forecast_;
  const std::int64_t i = k - f.apply_step;  // entry i - 1 is for step apply_step + i
  if (f.steps == 0 || i < 1 || i > f.steps || f.from_step < rc_.from_step) return;  // held
  const std::size_t channels = rc_.command_V.size;
  for (std::size_t c = 0; c < channels; ++c)
    rc_.command_V[c] = f.values[static_cast<std::size_t>(i - 1) * channels + c];
  rc_.from_step = f.from_step;
  rc_.apply_step = f.apply_step;
  rc_.flags = f.flags | amb::msg::kCommandForecast;
  rc_.forecast_index = static_cast<std::uint32_t>(i);
  ++counters_.forecast_steps;
}

bool RigLoop::publish_sample(std::int64_t k) noexcept {
  plant_.measure(m_);
  const std::int64_t stamp = std::llround(static_cast<double>(k) * e_.sample_time_s * 1e9);
  dds::to_msg(m_, e_.rig_id, stamp, k + 1 == e_.steps, held_, sm_);
  return sensor_.write(sm_);
}

RigLoop::Take RigLoop::take_command_for(std::int64_t k) noexcept {
  while (commands_.take(cm_)) {
    log_command(dds::monotonic_ns());
    const auto apply = static_cast<std::int64_t>(cm_.apply_step());
    if (apply == k) {
      if (accept_command()) {
        rc_ = incoming_;
        newest_from_ = std::max(newest_from_, rc_.from_step);
      } else {  // the last valid command stays held
        rc_.apply_step = k;
      }
      if ((rc_.flags & amb::msg::kCommandLinkDropped) != 0) ++counters_.held_commands;
      return Take::kHave;
    }
    if (apply > k) {
      out_of_order_step_ = cm_.apply_step();
      return Take::kOutOfOrder;
    }
  }
  return Take::kNotYet;
}

RigStep RigLoop::apply_and_step(std::int64_t k) noexcept {
  // The supervisor decides what the coils get over [t_k, t_k+1): the shore's command, the fallback's, or
  // a blend.
  const bool was_landing = sup_.landing();
  const ChannelVector& u = sup_.step(k, m_, rc_, newest_from_, newest_forecast_steps_);
  const auto mode = static_cast<std::uint32_t>(sup_.mode());
  sup_.act_on(plant_);  // the landing's drive and amplifier requests, from this step on
  plant_.truth(truth_);
  dds::to_msg(truth_, m_, rc_, u, mode, e_.rig_id, k, tm_);
  tm_.newest_from_step(newest_from_ < 0 ? dds::kNoCommand : static_cast<std::uint64_t>(newest_from_));
  if (sup_.landing()) {
    if (!was_landing) touchdowns_before_landing_ = truth_.touchdown_events;
    tm_.landing_phase(static_cast<std::uint32_t>(sup_.landing_phase()));
    tm_.landing_reason(static_cast<std::uint32_t>(sup_.landing_reason()));
    counters_.landing_phase = tm_.landing_phase();
    counters_.landing_reason = tm_.landing_reason();
    counters_.landing_peak_contact_force_N =
        std::max(counters_.landing_peak_contact_force_N, truth_.contact_force_N);
    counters_.landing_contacts = truth_.touchdown_events - touchdowns_before_landing_;
  }
  if (realtime_) tm_.wake_late_ns(wake_late_ns_);
  const std::int64_t logged_at = dds::monotonic_ns();
  log_.append<0>(logged_at, [this](amb::msg::RigLogBatch& b, std::size_t i) {
    b.sensor()[i] = sm_;
    b.truth()[i] = tm_;
  });
  log_.flush_due(logged_at);
  const std::int64_t t0 = dds::monotonic_ns();
  const plant::StepStatus st = plant_.step(u);
  held_.from_step = rc_.from_step;
  held_.command_V = u;
  held_.rig_mode = mode;
  counters_.safety = sup_.counters();
  counters_.rig_mode = mode;
  counters_.max_step_compute_s =
      std::max(counters_.max_step_compute_s, 1e-9 * static_cast<double>(dds::monotonic_ns() - t0));
  counters_.step = k + 1;
  // The experiment's touchdowns; the landing's contacts are counted apart.
  counters_.touchdown_events = sup_.landing() ? touchdowns_before_landing_ : truth_.touchdown_events;
  box_.write(counters_);
  const plant::BackendHealth& health = plant_.health();
  if (health.fault) return RigStep::kBackendFault;  // nothing left to land with: the outputs go to zero
  // A link that still answers but loses too many frames: land on the fallback while the frames still come.
  if (health.degraded) sup_.request_landing(safety::LandingReason::kHardware);
  return st == plant::StepStatus::kOk ? RigStep::kOk : RigStep::kPlantFailed;
}

RigStep RigLoop::realtime_step(std::int64_t k, std::int64_t deadline_ns) noexcept {
  const std::int64_t start = dds::monotonic_ns();
  wake_late_ns_ = start - deadline_ns;
  timing_.wake.record(wake_late_ns_);
  ++timing_.iterations;
  if (wake_late_ns_ > period_ns_) {  // behind our own schedule
    ++counters_.late_steps;
    ++timing_.behind_schedule;
  }
  // Every command that arrived goes to the slot of the step it is designed for.
  constexpr auto kSlots = static_cast<std::int64_t>(experiment::kMaxPlayoutSteps);
  while (commands_.take(cm_)) {
    log_command(deadline_ns);
    if (cm_.from_step() == dds::kNoCommand || cm_.apply_step() == dds::kNoCommand) {
      ++counters_.rejected_commands;
      continue;
    }
    if (!accept_command()) continue;  // counted: never applied, and it does not feed the watchdog
    const auto from = static_cast<std::int64_t>(cm_.from_step());
    const auto apply = static_cast<std::int64_t>(cm_.apply_step());
    if (from > newest_from_) {
      newest_from_ = from;
      newest_forecast_steps_ = incoming_forecast_.steps;
    }
    if (apply <= from || apply - k >= kSlots) {  // not a step after its sample, or beyond the buffer
      ++counters_.rejected_commands;
      continue;
    }
    if (apply < k) {  // its step has passed: the newest on-time command stays held, or its forecast plays
      ++counters_.late_commands;
      if (from > forecast_.from_step) forecast_.assign(incoming_forecast_);
      continue;
    }
    PlayoutSlot& slot = playout_[static_cast<std::size_t>(apply % kSlots)];
    slot.apply_step = apply;
    slot.command = incoming_;
    slot.forecast.assign(incoming_forecast_);
  }
  // The sample reports what acted before it (held_); then this step's command, or the last one held.
  PlayoutSlot& due = playout_[static_cast<std::size_t>(k % kSlots)];
  if (due.apply_step == k) {
    rc_ = due.command;
    if (due.command.from_step >= forecast_.from_step) forecast_.assign(due.forecast);
    due.apply_step = -1;
    ++counters_.on_time_steps;
  } else {
    if (k >= e_.loop_steps) ++counters_.missing_commands;
    play_forecast(k);
  }
  plant_.measure(m_);
  dds::to_msg(m_, e_.rig_id, dds::monotonic_ns(), k + 1 == e_.steps, held_, sm_);
  sensor_.write(sm_);  // best effort: a sample the transport refuses is a sample lost on the cable
  const RigStep st = apply_and_step(k);
  timing_.cost.record(dds::monotonic_ns() - start);
  if (deadline_ns >= next_timing_ns_) {
    timing_box_.write(timing_);
    next_timing_ns_ = deadline_ns + 100'000'000LL;
  }
  return st;
}

RigStep RigLoop::landing_step(std::int64_t k) noexcept {
  while (commands_.take(cm_)) log_command(dds::monotonic_ns());  // the shore's answers to the last samples
  plant_.measure(m_);
  dds::to_msg(m_, e_.rig_id, dds::monotonic_ns(), false, held_, sm_);  // logged, not published
  return apply_and_step(k);
}

int RigLoop::take_trailing_commands() noexcept {
  int n = 0;
  while (commands_.take(cm_)) {
    log_command(dds::monotonic_ns());
    ++n;
  }
  return n;
}

}  // namespace amb::rig
