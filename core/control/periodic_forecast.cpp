#include "core/control/periodic_forecast.hpp"

#include <cmath>
#include <numbers>

#include "core/control/controller.hpp"

namespace amb::control {

PeriodicForecast::PeriodicForecast(std::size_t channels, std::size_t history_steps, double sample_time_s,
                                   double limit_V)
    : channels_(channels),
      size_(history_steps + 2),
      ts_(sample_time_s),
      limit_V_(limit_V),
      values_(size_ * channels, 0.0),
      step_(size_, -1) {}

void PeriodicForecast::record(std::int64_t step, const ChannelVector& command_V) noexcept {
  if (step < 0) return;
  const auto row = static_cast<std::size_t>(step) % size_;
  step_[row] = step;
  for (std::size_t c = 0; c < channels_; ++c) values_[row * channels_ + c] = c < command_V.size ? command_V[c] : 0.0;
}

bool PeriodicForecast::at(double t, std::size_t c, double& v) const noexcept {
  const auto lo = static_cast<std::int64_t>(std::floor(t));
  if (lo < 0) return false;
  const double w = t - static_cast<double>(lo);
  const auto r0 = static_cast<std::size_t>(lo) % size_, r1 = static_cast<std::size_t>(lo + 1) % size_;
  if (step_[r0] != lo || (w > 0.0 && step_[r1] != lo + 1)) return false;
  v = (1.0 - w) * values_[r0 * channels_ + c] + (w > 0.0 ? w * values_[r1 * channels_ + c] : 0.0);
  return std::isfinite(v);  // a command of a broken controller ([fault.command]) forecasts nothing
}

int PeriodicForecast::forecast(std::int64_t step, double speed_rad_s, int steps,
                               std::span<double> out) const noexcept {
  if (steps <= 0 || !(speed_rad_s > 0.0) || !std::isfinite(speed_rad_s)) return 0;
  const double N = 2.0 * std::numbers::pi / (speed_rad_s * ts_);  // samples per revolution
  if (N < static_cast<double>(steps) || N > static_cast<double>(size_ - 2)) return 0;
  if (out.size() < static_cast<std::size_t>(steps) * channels_) return 0;
  const auto now = static_cast<std::size_t>(step) % size_;
  if (step_[now] != step) return 0;
  const double back = static_cast<double>(step) - N;
  for (std::size_t c = 0; c < channels_; ++c) {
    double then = 0.0;
    if (!at(back, c, then)) return 0;
    const double present = values_[now * channels_ + c];
    if (!std::isfinite(present)) return 0;
    for (int i = 1; i <= steps; ++i) {
      double later = 0.0;
      if (!at(back + i, c, later)) return 0;
      bool clipped = false;
      out[static_cast<std::size_t>(i - 1) * channels_ + c] = bounded_command(present + later - then, limit_V_, clipped);
    }
  }
  return steps;
}

}  // namespace amb::control
