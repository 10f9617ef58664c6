#include "core/monitor/landing_summary.hpp"

#include <algorithm>
#include <cmath>

namespace amb::monitor {

using nlohmann::json;

const char* landing_phase_name(std::uint32_t phase) {
  static constexpr const char* kNames[] = {"none", "spin_down", "descent", "settle", "amplifiers_off", "landed"};
  return phase < std::size(kNames) ? kNames[phase] : "?";
}

const char* landing_reason_name(std::uint32_t reason) {
  static constexpr const char* kNames[] = {"none", "end_of_run", "signal", "cannot_hold", "command", "hardware"};
  return reason < std::size(kNames) ? kNames[reason] : "?";
}

std::optional<LandingSummary> summarize_landing(const SampleLogReader& reader, const LogMetadata& meta) {
  if (reader.count(Stream::kLanding) == 0) return std::nullopt;
  const std::vector<TruthRecord> rows = reader.landing();
  LandingSummary out;
  const TruthRecord& first = rows.front();
  const TruthRecord& last = rows.back();
  out.reason = landing_reason_name(first.landing_reason);
  out.landed = last.landing_phase == 5;  // kLandingPhaseLanded
  out.start_s = first.time_s;
  out.early = first.step < meta.expected_steps;
  out.contacts = last.touchdown_events - first.touchdown_events + (first.contact != 0 ? 1U : 0U);
  json phases = json::array();
  std::uint32_t phase = 0;
  double peak_held = 0.0;  // the largest displacement while the bearings still held it, / clearance
  for (const TruthRecord& r : rows) {
    if (r.step < meta.expected_steps) ++out.rows_within_run;
    out.peak_contact_force_N = std::max(out.peak_contact_force_N, r.contact_force_N);
    if (r.landing_phase != phase) {
      phase = r.landing_phase;
      phases.push_back({{"phase", landing_phase_name(phase)}, {"start_s", r.time_s}, {"step", r.step}});
    }
    if (r.landing_phase <= 3 && meta.clearance_m > 0.0) {  // spin-down, descent, settle
      for (std::uint32_t c = 0; c < r.channel_count && c < r.displacement_bearing_m.size(); ++c)
        peak_held = std::max(peak_held, std::abs(r.displacement_bearing_m[c]) / meta.clearance_m);
    }
  }
  constexpr double kRadSToRpm = 60.0 / (2.0 * 3.14159265358979323846);
  out.section = {{"reason", out.reason},
                 {"landed", out.landed},
                 {"early", out.early},
                 {"start_s", out.start_s},
                 {"start_step", first.step},
                 {"end_s", last.time_s},
                 {"duration_s", last.time_s - first.time_s + 1.0 / meta.sample_rate_hz},
                 {"speed_at_start_rpm", first.speed_rad_s * kRadSToRpm},
                 {"speed_at_end_rpm", last.speed_rad_s * kRadSToRpm},
                 {"peak_contact_force", out.peak_contact_force_N},
                 {"contact_force_unit", meta.rig == "beam" ? "N m" : "N"},
                 {"contacts", out.contacts},
                 {"peak_displacement_before_contact_fraction", peak_held},
                 {"phases", phases},
                 {"note", "outside every judged window; its contacts are not among the experiment's touchdowns"}};
  return out;
}

}  // namespace amb::monitor
