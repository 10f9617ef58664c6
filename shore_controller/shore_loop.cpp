#include "shore_controller/shore_loop.hpp"

#include <algorithm>

#include "core/dds/app.hpp"
#include "core/dds/convert.hpp"
#include "core/util/error.hpp"

namespace amb::shore {

ShoreLoop::ShoreLoop(const experiment::Experiment& e, control::Controller& controller, SensorReader& sensor,
                     CommandWriter& command, Log& log)
    : e_(e),
      controller_(controller),
      sensor_(sensor),
      command_(command),
      log_(log),
      lockstep_(e.mode == "lockstep"),
      sync_(e) {
  const int channels = std::max(1, controller.output_size());
  if (e.forecast_steps > 0 && e.forecast == "periodic") {
    if (e.forecast_steps * channels > static_cast<int>(kMaxForecastValues))
      throw ConfigError("realtime.forecast_steps = " + std::to_string(e.forecast_steps) + ": at most " +
                        std::to_string(kMaxForecastValues / static_cast<std::size_t>(channels)) +
                        " steps of " + std::to_string(channels) + " channels");
    periodic_ = std::make_unique<control::PeriodicForecast>(static_cast<std::size_t>(channels),
                                                            kPeriodicHistory, e.sample_time_s,
                                                            e.rig_info.command_limit_V);
  } else if (e.forecast_steps > controller.max_forecast_steps())
    throw ConfigError("realtime.forecast_steps = " + std::to_string(e.forecast_steps) + ": controller \"" +
                      controller.name() + "\" forecasts at most " +
                      std::to_string(controller.max_forecast_steps()) + " steps");
}

int ShoreLoop::serve() noexcept {
  int n = 0;
  std::int64_t received = 0;
  const std::int64_t offset = lockstep_ ? 0 : dds::realtime_minus_monotonic_ns();
  while (sensor_.take(sm_, received)) {
    if (sm_.rig_id() != e_.rig_id) continue;
    answer(sm_, lockstep_ ? 0 : received - offset);
    ++n;
  }
  log_.flush_due(dds::monotonic_ns());
  return n;
}

void ShoreLoop::answer(const amb::msg::SensorSample& sm, std::int64_t received_ns) noexcept {
  const std::int64_t t0 = dds::monotonic_ns();
  if (received_ns > 0) timing_.wake.record(t0 - received_ns);
  dds::to_controller_input(sm, static_cast<std::size_t>(controller_.input_size()),
                           experiment::reference_V(e_, static_cast<std::int64_t>(sm.step())), in_);
  // The loop delay the plant really has, from step counts alone (no shared clock): the command computed
  // from sample f acted over [t_k-1, t_k), so it was applied k - 1 - f samples after its sample.
  if (sm.last_applied_from_step() != dds::kNoCommand && sm.step() > sm.last_applied_from_step()) {
    counters_.measured_loop_delay_steps =
        static_cast<std::int64_t>(sm.step() - sm.last_applied_from_step()) - 1;
    if (counters_.measured_loop_delay_steps != e_.loop_steps) ++counters_.delay_departures;
  }
  if (const std::int64_t lost = sync_.blind_steps(static_cast<std::int64_t>(sm.step())); lost > 0)
    safety::answer_blind(controller_, static_cast<std::int64_t>(sm.step()), lost, blind_in_, out_);
  controller_.update(in_, out_);
  experiment::apply_command_fault(e_, static_cast<std::int64_t>(sm.step()), out_.command_V);
  const double dt = 1e-9 * static_cast<double>(dds::monotonic_ns() - t0);
  counters_.max_update_s = std::max(counters_.max_update_s, dt);
  const std::uint64_t slot = recent_count_.load(std::memory_order_relaxed);
  recent_update_s_[slot % kUpdateWindow].store(static_cast<float>(dt), std::memory_order_relaxed);
  recent_count_.store(slot + 1, std::memory_order_release);
  ++counters_.updates;
  if (out_.input_rejected) ++counters_.rejected_samples;
  if (out_.saturated) ++counters_.saturated_updates;
  dds::to_msg(out_, e_.rig_id, sm.step(), sm.step() + static_cast<std::uint64_t>(e_.loop_steps),
              lockstep_ ? sm.stamp_ns() : dds::monotonic_ns(), cm_);
  // The controller's forecast of its next commands travels with this one (packetized predictive control):
  // the rig plays it if the commands after this one do not reach it in time (and checks it as it checks
  // the command: a command with an invalid voltage is dropped with its forecast).
  // At speed the periodic forecast repeats the revolution before; below that speed (or without its
  // history) the controller's own, if it gives one.
  if (e_.forecast_steps > 0) {
    int given = 0;
    if (periodic_) {
      periodic_->record(static_cast<std::int64_t>(sm.step()), out_.command_V);
      given = periodic_->forecast(static_cast<std::int64_t>(sm.step()), sm.speed_rad_s(), e_.forecast_steps,
                                  cm_.forecast_V());
      if (given > 0) ++counters_.periodic_forecasts;
    }
    if (given == 0) given = controller_.forecast(e_.forecast_steps, cm_.forecast_V());
    if (given > 0) ++counters_.forecast_commands;
    cm_.forecast_steps(static_cast<std::uint32_t>(given));
  }
  counters_.synchronized = sync_.on_sample(static_cast<std::int64_t>(sm.step()));
  if (counters_.synchronized) cm_.status_flags(cm_.status_flags() | amb::msg::kCommandSynchronized);
  if (sm.rig_mode() != amb::msg::kRigModeShore) ++counters_.samples_on_fallback;
  const bool sent = command_.write(cm_);
  // The log after the command has gone: what was taken and what was sent, then a due batch.
  const std::int64_t now = dds::monotonic_ns();
  log_.append<0>(now, [&sm](amb::msg::ShoreLogBatch& b, std::size_t i) { b.sensor()[i] = sm; });
  if (sent) {
    log_.append<1>(now, [this](amb::msg::ShoreLogBatch& b, std::size_t i) { b.command()[i] = cm_; });
  } else {
    ++counters_.failed_command_writes;
  }
  log_.flush_due(now);
  counters_.step = sm.step();
  if ((sm.status_flags() & amb::msg::kSensorFinal) != 0) counters_.final_answered = true;
  box_.write(counters_);
  if (!lockstep_) {
    const std::int64_t done = dds::monotonic_ns();
    timing_.cost.record(done - t0);
    ++timing_.iterations;
    if (done >= next_timing_ns_) {
      timing_box_.write(timing_);
      next_timing_ns_ = done + 100'000'000LL;
    }
  }
}

double ShoreLoop::median_update_s() const noexcept {
  const std::uint64_t count = recent_count_.load(std::memory_order_acquire);
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(count, kUpdateWindow));
  if (n == 0) return 0.0;
  std::array<float, kUpdateWindow> scratch;
  for (std::size_t i = 0; i < n; ++i) scratch[i] = recent_update_s_[i].load(std::memory_order_relaxed);
  std::nth_element(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   scratch.begin() + static_cast<std::ptrdiff_t>(n));
  return static_cast<double>(scratch[n / 2]);
}

}  // namespace amb::shore
