// The run folder's report.md (see run_report.hpp).
#include "core/monitor/run_report.hpp"
#include "core/monitor/regulation_table.hpp"

#include <sstream>

namespace amb::monitor {

using nlohmann::json;

namespace {

std::string us(const json& seconds) { return format_g(seconds.get<double>() * 1e6, 3); }

/// The "Safety" section: who held the rig, the watchdog's episodes and the mode changes.
void format_safety(std::ostringstream& r, const SafetySummary& sf) {
  const json& j = sf.section;
  r << "\n## Safety\n\n";
  r << "- Fallback " << (j["fallback_enabled"].get<bool>() ? "on" : "off") << ", watchdog threshold "
    << j["watchdog_steps"] << " samples";
  if (j.value("forecast_steps", 0) > 0) r << " after a forecast of " << j["forecast_steps"] << " samples";
  r << "; " << sf.watchdog_trips << " trips, " << sf.handovers
    << " handovers back to the shore, " << format_g(sf.fallback_s, 4) << " s on the fallback or blending; "
    << "largest command age " << j["max_command_age_steps"] << " samples; the run ended with the "
    << j["final_mode"].get<std::string>() << " in control; DDS declared amb-link's command writer not alive "
    << sf.command_liveliness_lost << " times.\n";
  if (!sf.episodes.empty()) {
    r << "\n| start (s) | detection delay (samples) | largest age (samples) | back in control after the fault (s) |\n"
         "|---|---|---|---|\n";
    constexpr std::size_t kMaxRows = 50;
    const json& eps = j["episodes"];
    for (std::size_t i = 0; i < eps.size() && i < kMaxRows; ++i) {
      const json& e = eps[i];
      auto cell = [](const json& v) { return v.is_null() ? std::string("-") : v.dump(); };
      r << "| " << format_g(e["start_time_s"].get<double>(), 6) << " | " << cell(e["detection_delay_steps"])
        << " | " << e["max_command_age_steps"] << " | "
        << (e["back_in_control_s"].is_null() ? std::string("-") : format_g(e["back_in_control_s"].get<double>(), 4))
        << " |\n";
    }
    if (eps.size() > kMaxRows) r << "\n(" << eps.size() - kMaxRows << " more in summary.json)\n";
  }
}

/// The "Landing" section: how the rig put the rotor down, outside every judged window.
void format_landing(std::ostringstream& r, const LandingSummary& l) {
  const json& j = l.section;
  r << "\n## Landing\n\n";
  r << "- " << (l.landed ? "Landed" : "Did NOT finish landing") << " (" << l.reason << "), from "
    << format_g(l.start_s, 6) << " s for " << format_g(j["duration_s"].get<double>(), 4) << " s, from "
    << format_g(j["speed_at_start_rpm"].get<double>(), 5) << " rpm to "
    << format_g(j["speed_at_end_rpm"].get<double>(), 3) << " rpm.\n";
  r << "- Peak contact force " << format_g(l.peak_contact_force_N, 4) << " "
    << j["contact_force_unit"].get<std::string>() << ", " << l.contacts
    << " contacts (not counted among the experiment's touchdowns); largest displacement before the "
       "amplifiers switched off "
    << format_g(100.0 * j["peak_displacement_before_contact_fraction"].get<double>(), 3)
    << " % of the clearance.\n";
  r << "\n| phase | from (s) |\n|---|---|\n";
  for (const json& p : j["phases"])
    r << "| " << p["phase"].get<std::string>() << " | " << format_g(p["start_s"].get<double>(), 6) << " |\n";
}

/// The "Real time" section: per process its loop timing, the rig's steps on time, the command ages and
/// the verdict (definitions in realtime_summary.hpp).
void format_realtime(std::ostringstream& r, const RealtimeSummary& rt, const Plots& plots) {
  const json& j = rt.section;
  r << "\n## Real time\n\n";
  r << "| process | iterations | behind schedule | wake p50 / p99 / max (us) | cost p50 / p99 / max (us) |\n"
       "|---|---|---|---|---|\n";
  for (const char* p : {"rig", "shore", "link"}) {
    const json& t = j["processes"][p];
    if (t.is_null()) {
      r << "| " << p << " | not reported | | | |\n";
      continue;
    }
    r << "| " << p << " | " << t["iterations"] << " | " << t["behind_schedule"] << " ("
      << format_g(t["behind_schedule_fraction"].get<double>() * 100.0, 3) << " %) | " << us(t["wake_p50_s"])
      << " / " << us(t["wake_p99_s"]) << " / " << us(t["wake_max_s"]) << " | " << us(t["cost_p50_s"]) << " / "
      << us(t["cost_p99_s"]) << " / " << us(t["cost_max_s"]) << " |\n";
  }
  const json& ot = j["on_time"];
  r << "\n- Steps on time (applied the command designed for them, from step " << ot["counted_from_step"]
    << " on): **" << format_g(ot["fraction"].get<double>() * 100.0, 4) << " %** (" << ot["on_time_steps"]
    << " of " << ot["steps"] << "; " << ot["missing_steps"]
    << " without it played a forecast or held an older command)\n";
  if (!j["rig"].is_null()) {
    r << "- Rig: " << j["rig"]["late_commands"] << " late, " << j["rig"]["rejected_commands"]
      << " rejected commands";
    if (j["rig"].contains("forecast_steps"))
      r << "; " << j["rig"]["forecast_steps"] << " steps played from the shore's forecast";
    r << "\n";
  }
  if (!j["shore"].is_null())
    r << "- Shore: measured loop delay " << j["shore"]["measured_loop_delay_steps"] << " samples, "
      << j["shore"]["delay_departures"] << " departures from the design\n";
  const auto age_line = [&r](const char* what, const json& a) {
    if (a.is_null()) {
      r << "- " << what << ": not in the log\n";
      return;
    }
    r << "- " << what << " (samples) p50 / p99 / p99.9 / max: " << a["p50"] << " / " << a["p99"] << " / "
      << a["p999"] << " / " << a["max"] << "\n";
  };
  age_line("Age of the command applied", j["applied_age_steps"]);
  age_line("Age of the newest command received (arrival)", j["arrival_age_steps"]);
  r << "- Loop delay: design " << j["loop_steps"] << " samples = cable " << j["cable_loop_steps"]
    << " + jitter budget " << j["jitter_budget_steps"] << "\n";
  r << "\n**Verdict: ";
  if (!rt.sustained) {
    r << "unknown**";
  } else {
    r << (*rt.sustained ? "the host sustained the sample rate**"
                        : "the host did not sustain the sample rate**");
  }
  for (const std::string& why : rt.reasons) r << "\n  - " << why;
  r << "\n\n";
  if (rt.needed_jitter_budget_steps) {
    const std::int64_t need = *rt.needed_jitter_budget_steps;
    r << "Budget this host needs (p99.9 arrival age - cable loop + 1): set `jitter_budget_steps = " << need
      << "`";
    if (need > j["jitter_budget_steps"].get<std::int64_t>())
      r << " (the run had " << j["jitter_budget_steps"] << ")";
    r << ".\n\n";
  }
  for (std::size_t i = 0; i < plots.scripts.size(); ++i) {
    const std::string& stem = plots.scripts[i].stem;
    if (stem == "command_age" || stem == "wake_late")
      r << "![" << plots.scripts[i].title << "](" << plots.files[i] << ")\n\n";
  }
}

}  // namespace

std::string format_report(const RunDescription& run, const RunSummary& rs, const nlohmann::json& summary,
                          const Plots& plots) {
  const LogMetadata& meta = run.meta;
  const std::size_t n = run.channels;
  const bool metres = run.metres;
  const bool is_rotor = run.is_rotor;
  std::ostringstream r;
  const double vs = metres ? 1e6 : 1.0;
  const std::string vu = metres ? "um" : "rad";
  r << "# Run `" << meta.name << "`\n\n";
  r << "| | |\n|---|---|\n";
  r << "| rig / mode | " << meta.rig << " / " << meta.mode << " |\n";
  r << "| duration | " << format_g(summary["duration_s"].get<double>()) << " s at "
    << format_g(meta.sample_rate_hz) << " Hz |\n";
  r << "| ok (streams complete" << (rs.realtime ? ", real time sustained" : "") << ") | "
    << (rs.ok ? "yes" : "**no**") << " |\n";
  for (const std::string& why : rs.not_ok_reasons) r << "| not ok because | " << why << " |\n";
  r << "| stable | " << (rs.stable ? "yes" : "**no**") << " |\n";
  r << "| samples expected / logged / gaps | " << rs.total.expected << " / " << rs.total.logged << " / "
    << rs.total.gaps << " |\n";
  r << "| loop delay configured | " << format_g(meta.configured_delay_s * 1e3) << " ms (" << meta.loop_steps
    << " steps) |\n";
  r << "| loop delay measured p50 / p99 / max | " << format_g(rs.loop_delay_s(0.5) * 1e3) << " / "
    << format_g(rs.loop_delay_s(0.99) * 1e3) << " / "
    << format_g(summary["delay"]["measured_max_s"].get<double>() * 1e3) << " ms (" << rs.loop_delay.count()
    << " steps) |\n";
  r << "| touchdown events | " << rs.touchdowns << " |\n";
  r << "| speed | " << format_g(rs.speed_min_rpm) << " .. " << format_g(rs.speed_max_rpm) << " rpm |\n";
  r << "| samples from | " << summary.value("sample_source", rs.sample_source) << " |\n\n";
  if (!summary.value("plant_truth", true))
    r << "On hardware (" << summary.value("hardware", std::string("?"))
      << ") there is no plant truth: every figure here is judged from the sensors (displacement = sensor "
         "voltage / sensor gain), and there is no force, current or touchdown count.\n\n";

  r << "## Standards\n\n";
  r << "- ISO 14839-2 zone (max orbit radius against Cmin = " << format_g(meta.clearance_m * vs) << " " << vu
    << "; A/B 0.3, B/C 0.4, C/D 0.5 Cmin): **" << zone_name(rs.worst_zone) << "**\n";
  if (metres && is_rotor) {
    r << "- API 617 pk-pk limit min(25.4, 25.4 sqrt(12000/N)) um: **" << (rs.api617_ok ? "met" : "exceeded")
      << "**\n";
    r << "- 0.075 mm zero-to-peak (ch. 5.1.4): **" << (rs.vib_0pk_ok ? "met" : "exceeded") << "**\n";
  } else {
    r << "- API 617 and the 0.075 mm limit apply to rotor displacements only.\n";
  }
  r << "\n## Windows\n\nVibration in " << vu << " (0-pk = max |x| about the bearing centre; 1X = 0-pk of the "
    << "synchronous component, keyphasor-referenced least squares over whole revolutions).\n\n";
  auto table = [&](const std::string& title, const std::vector<std::pair<std::string, std::string>>& cols,
                   double scale_factor) {
    r << "### " << title << "\n\n| window | t (s) |";
    for (std::size_t k = 0; k < n; ++k) {
      for (const auto& c : cols) r << ' ' << meta.channel_names[k] << ' ' << c.second << " |";
    }
    r << "\n|---|---|";
    for (std::size_t k = 0; k < n * cols.size(); ++k) r << "---|";
    r << "\n";
    for (const json& jw : rs.windows) {
      r << "| " << jw["label"].get<std::string>() << " | " << format_g(jw["t0_s"].get<double>()) << " - "
        << format_g(jw["t1_s"].get<double>()) << " |";
      for (std::size_t k = 0; k < n; ++k) {
        for (const auto& c : cols) {
          r << ' ' << format_g(jw["channels"][meta.channel_names[k]][c.first].get<double>() * scale_factor)
            << " |";
        }
      }
      r << "\n";
    }
    r << "\n";
  };
  table("Vibration (" + vu + ")", {{"vib_0pk_m", "0-pk"}, {"vib_pkpk_m", "pk-pk"}, {"vib_1x_m", "1X"}}, vs);
  table("Control voltage (V)", {{"ctl_pkpk_V", "pk-pk"}, {"ctl_1x_V", "1X"}}, 1.0);
  table(std::string("AMB force 1X (") + (is_rotor ? "N" : "N m") + ")", {{"force_1x_N", "1X"}}, 1.0);
  r << "### Orbits and verdicts per window\n\n| window | speed (rpm) | revolutions | max radius (" << vu
    << ") | radius / Cmin | ISO 14839-2 | API 617 |";
  for (const auto& p : run.planes) {
    if (p.y >= 0) r << ' ' << p.name << " major / minor (" << vu << ") |";
  }
  r << "\n|---|---|---|---|---|---|---|";
  for (const auto& p : run.planes) {
    if (p.y >= 0) r << "---|";
  }
  r << "\n";
  for (const json& jw : rs.windows) {
    r << "| " << jw["label"].get<std::string>() << " | " << format_g(jw["speed_mean_rpm"].get<double>())
      << " | " << format_g(jw["revolutions"].get<double>()) << " | "
      << format_g(jw["max_radius_m"].get<double>() * vs) << " | "
      << format_g(jw["radius_over_cmin"].get<double>(), 3) << " | "
      << jw["iso14839_2_zone"].get<std::string>() << " | "
      << (metres && is_rotor ? (jw["api617_ok"].get<bool>() ? "ok" : "exceeded") : "n/a") << " |";
    for (const auto& p : run.planes) {
      if (p.y < 0) continue;
      const json& o = jw["orbits"][p.name];
      r << ' ' << format_g(o["major_m"].get<double>() * vs) << " / "
        << format_g(o["minor_m"].get<double>() * vs) << " |";
    }
    r << "\n";
  }
  if (summary.contains("regulation") && summary["regulation"].is_object()) {
    r << "\n## Regulation: before and after (table 5.1)\n\nWindow `" << kRegulatorOffWindow
      << "` (before the regulator is switched on) against `" << kRegulatorOnWindow << "` (settled after it).\n\n"
      << format_regulation_markdown(summary["regulation"], summary.value("displacement_unit", "m"));
  }
  if (rs.realtime) format_realtime(r, *rs.realtime, plots);
  if (rs.safety) format_safety(r, *rs.safety);
  if (rs.landing) format_landing(r, *rs.landing);
  r << "\n## Streams\n\n| stream | expected | logged | gaps | duplicates |\n|---|---|---|---|---|\n";
  for (const auto& [name, j] : rs.streams.items()) {
    if (!j.contains("expected")) {
      r << "| " << name << " | | " << j["logged"] << " | | |\n";
    } else {
      r << "| " << name << " | " << j["expected"] << " | " << j["logged"] << " | " << j["gaps"] << " | "
        << j["duplicates"] << " |\n";
    }
  }
  r << "\n## Events\n\n";
  if (rs.events.empty()) {
    r << "None.\n";
  } else {
    r << "| t (s) | kind | value | text |\n|---|---|---|---|\n";
    constexpr std::size_t kMaxEventsInReport = 100;
    for (std::size_t i = 0; i < rs.events.size() && i < kMaxEventsInReport; ++i) {
      const EventRecord& e = rs.events[i];
      r << "| " << format_g(e.time_s, 6) << " | " << e.kind_view() << " | " << format_g(e.value) << " | "
        << e.text_view() << " |\n";
    }
    if (rs.events.size() > kMaxEventsInReport)
      r << "\n(" << rs.events.size() - kMaxEventsInReport << " more in summary.json)\n";
  }
  r << "\n## Plots\n\n";
  if (!plots.ok)
    r << "Plots were not rendered: " << (plots.note.empty() ? "disabled" : plots.note)
      << ". The gnuplot scripts and data are in plots/.\n\n";
  for (std::size_t i = 0; i < plots.scripts.size(); ++i) {
    const std::string& stem = plots.scripts[i].stem;
    if (rs.realtime && (stem == "command_age" || stem == "wake_late")) continue;  // under "Real time"
    r << "![" << plots.scripts[i].title << "](" << plots.files[i] << ")\n\n";
  }
  return r.str();
}

}  // namespace amb::monitor
