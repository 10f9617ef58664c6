#include "core/experiment/safety_settings.hpp"

#include "core/config/toml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include "core/rig/speed_profile.hpp"
#include "core/util/error.hpp"

namespace amb::experiment {

void read_safety(const toml::table* safety, Experiment& e) {
  using config::in_range;
  config::TableReader r(safety, "safety");
  SafetySettings& s = e.safety;
  s.fallback = r.boolean("fallback", true);
  // The threshold must leave room for the loop delay itself (a command is that old when it is applied)
  // and stay inside the playout buffer.
  s.watchdog_steps = static_cast<int>(r.integer("watchdog_steps", 0, [&](double v) -> std::string {
    if (v == 0.0) return "";
    if (v <= e.loop_steps)
      return "must be 0 (the loop delay + 3) or more than the loop delay, " + std::to_string(e.loop_steps) +
             " samples: every command is that old when it is applied";
    if (v > 100000) return "must be at most 100000 samples";
    return "";
  }));
  s.takeover_s = r.number("takeover_s", 10e-3, in_range(0.0, 1.0));
  s.handover_s = r.number("handover_s", 20e-3, in_range(0.0, 10.0));
  s.sync_s = r.number("sync_s", 50e-3, in_range(0.0, 10.0));
  r.finish();
  e.fallback_gains = rig::parse_fallback_gains(e.rig_table, e.rig_file.filename().string(), e.sample_time_s);
  if (s.fallback && !e.fallback_gains.present) {
    throw ConfigError("safety.fallback = true: the rig file " + e.rig_file.string() +
                      " has no [fallback] table with the gains of the rig's local controller (or set "
                      "safety.fallback = false to study the bare loop)");
  }
}

toml::table read_fault(const toml::table* fault, Experiment& e) {
  config::TableReader r(fault, "fault");
  toml::table resolved;
  if (const toml::table* c = r.table("command")) {
    config::TableReader cr(c, "fault.command");
    e.command_fault.kind = cr.string("kind", std::nullopt, {"nan", "inf", "out_of_range"});
    const double t0 = cr.number("start_s", std::nullopt, config::in_range(0.0, e.duration_s));
    const double t1 = cr.number("end_s", std::nullopt, config::in_range(0.0, e.duration_s));
    if (!(t1 > t0)) cr.fail("end_s", config::format_number(t1), "must be after start_s = " + config::format_number(t0));
    const std::string& k = e.command_fault.kind;
    e.command_fault.value_V = k == "nan"   ? std::numeric_limits<double>::quiet_NaN()
                              : k == "inf" ? std::numeric_limits<double>::infinity()
                                           : 100.0 * e.rig_info.command_limit_V;
    e.command_fault.start_step = std::llround(t0 / e.sample_time_s);
    e.command_fault.end_step = std::llround(t1 / e.sample_time_s);
    cr.finish();
    resolved.insert_or_assign("command", cr.resolved());
  }
  r.finish();
  return resolved;
}

void read_landing(const toml::table* landing, Experiment& e) {
  using config::in_range;
  config::TableReader r(landing, "landing");
  LandingSettings& l = e.landing;
  l.enabled = r.boolean("enabled", true);
  const double max_rpm = e.rig_info.max_speed_rad_s / plant::kRpmToRadS;
  // From the rig's top speed to standstill in 1 ms at the fastest, in an hour at the slowest.
  l.spin_down_rpm_per_s = r.number("spin_down_rpm_per_s", 20000.0,
                                   in_range(std::max(1.0, max_rpm) / 3600.0, std::max(1.0, max_rpm) * 1e3));
  l.descent_s = r.number("descent_s", 0.2, in_range(e.sample_time_s, 60.0));
  l.settle_s = r.number("settle_s", 0.05, in_range(0.0, 60.0));
  l.amplifiers_off_s = r.number("amplifiers_off_s", 0.02, in_range(0.0, 10.0));
  l.rest_s = r.number("rest_s", 0.05, in_range(e.sample_time_s, 10.0));
  l.hold_fraction = r.number("hold_fraction", 0.5, in_range(0.0, 1.0, true));
  l.at_s = r.number("at_s", -1.0, [&](double v) -> std::string {
    if (v == -1.0 || (v >= 0.0 && v <= e.duration_s)) return "";
    return "must be within the run, [0, " + config::format_number(e.duration_s) +
           "] s (or -1: at the end of the experiment)";
  });
  r.finish();
  const std::string label = e.rig_file.filename().string() + ": landing";
  const toml::table* rig = e.rig_table["landing"].as_table();
  l.rest_V.clear();
  if (rig != nullptr) {
    config::TableReader rr(rig, label);
    const std::size_t n = e.rig_info.sensor_channels.size();
    l.rest_V = rr.number_array("rest_V", std::nullopt,
                               in_range(-e.rig_info.sensor_limit_V, e.rig_info.sensor_limit_V));
    if (l.rest_V.size() != n)
      rr.fail("rest_V", std::to_string(l.rest_V.size()) + " entries",
              "must have one entry per sensor channel (" + std::to_string(n) + ")");
    rr.finish();
  }
  if (l.enabled && l.rest_V.empty()) {
    throw ConfigError("landing.enabled = true: the rig file " + e.rig_file.string() +
                      " has no [landing] rest_V (the sensor readings with the rotor at rest on its touchdown "
                      "bearings); or set landing.enabled = false");
  }
}

toml::table landing_to_toml(const LandingSettings& l) {
  // rest_V is the rig file's, resolved with it.
  return toml::table{{"enabled", l.enabled},
                     {"spin_down_rpm_per_s", l.spin_down_rpm_per_s},
                     {"descent_s", l.descent_s},
                     {"settle_s", l.settle_s},
                     {"amplifiers_off_s", l.amplifiers_off_s},
                     {"rest_s", l.rest_s},
                     {"hold_fraction", l.hold_fraction},
                     {"at_s", l.at_s}};
}

toml::table safety_to_toml(const SafetySettings& s) {
  return toml::table{{"fallback", s.fallback},
                     {"watchdog_steps", s.watchdog_steps},
                     {"takeover_s", s.takeover_s},
                     {"handover_s", s.handover_s},
                     {"sync_s", s.sync_s}};
}

}  // namespace amb::experiment
