#include "core/monitor/log_metadata.hpp"

namespace amb::monitor {

LogMetadata log_metadata(const experiment::Experiment& e) {
  LogMetadata m;
  m.name = e.name;
  m.rig = e.rig;
  m.mode = e.mode;
  m.sample_rate_hz = 1.0 / e.sample_time_s;
  m.duration_s = e.duration_s;
  m.configured_delay_s = e.loop_steps * e.sample_time_s;
  m.loop_steps = e.loop_steps;
  m.cable_loop_steps = e.cable_loop_steps;
  m.jitter_budget_steps = e.jitter_budget_steps;
  m.watchdog_steps = experiment::watchdog_threshold_steps(e);
  m.forecast_steps = e.forecast_steps;
  m.fallback = e.safety.fallback;
  m.expected_steps = static_cast<std::uint64_t>(e.steps);
  m.channel_names = e.rig_info.sensor_channels;
  m.clearance_m = e.rig_info.clearance_m;
  m.displacement_unit = e.rig_info.displacement_unit;
  m.windows = e.windows;
  m.config_toml = experiment::resolved_toml(e);
  return m;
}

}  // namespace amb::monitor
