#include "core/experiment/safety_settings.hpp"

#include "core/config/toml_reader.hpp"

#include <cmath>
#include <limits>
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

toml::table safety_to_toml(const SafetySettings& s) {
  return toml::table{{"fallback", s.fallback},
                     {"watchdog_steps", s.watchdog_steps},
                     {"takeover_s", s.takeover_s},
                     {"handover_s", s.handover_s},
                     {"sync_s", s.sync_s}};
}

}  // namespace amb::experiment
