#include "core/monitor/safety_summary.hpp"

#include <algorithm>
#include <limits>

#include "core/experiment/experiment.hpp"

namespace amb::monitor {

namespace {

using nlohmann::json;
constexpr std::uint64_t kNone = std::numeric_limits<std::uint64_t>::max();

const char* mode_name(std::uint32_t m) {
  switch (m) {
    case 0:
      return "shore";
    case 1:
      return "fallback";
    case 2:
      return "handover";
    default:
      return "unknown";
  }
}

json or_null(std::int64_t v) { return v >= 0 ? json(v) : json(nullptr); }

}  // namespace

std::optional<SafetySummary> summarize_safety(const SampleLogReader& reader, const LogMetadata& meta,
                                              std::size_t read_block_records) {
  if (!reader.has_member(Stream::kTruth, "rig_mode")) return std::nullopt;
  SafetySummary out;
  const double ts = meta.sample_rate_hz > 0.0 ? 1.0 / meta.sample_rate_hz : 0.0;
  // The rig trips past its threshold counted from the end of the newest command's forecast, while it has
  // gone no longer than the forecast plus the threshold's margin without its designed command in a row
  // (subsea_rig/rig_loop.cpp); the same rule here, from the truth's applied_apply_step.
  const std::int64_t threshold = meta.watchdog_steps;
  std::int64_t off_design = 0;
  const std::int64_t loop = meta.loop_steps;
  json events = json::array();
  std::uint32_t mode = 0;
  std::uint64_t off_shore_steps = 0;
  std::int64_t max_age = 0;
  SafetyEpisode* open = nullptr;  // the episode whose fault has not ended or whose handover is pending
  reader.for_each_truth_timing(read_block_records, [&](const TruthTiming& r) {
    const auto k = static_cast<std::int64_t>(r.step);
    const std::int64_t age =
        r.newest_from_step == kNone ? k + 1 : k - static_cast<std::int64_t>(r.newest_from_step);
    max_age = std::max(max_age, age);
    off_design = r.applied_apply_step == r.step ? 0 : off_design + 1;
    const std::int64_t cover = experiment::watchdog_cover_steps(meta.forecast_steps, off_design, threshold, loop);
    // A trip the ages alone do not show (a command that carried a shorter forecast) opens its episode too.
    const bool tripped = mode != 1 && r.rig_mode == 1 && open == nullptr;
    if ((threshold > 0 && age > threshold + cover) || tripped) {
      if (open == nullptr) {
        out.episodes.push_back(SafetyEpisode{});
        open = &out.episodes.back();
        open->over_step = k;
      }
      open->fault_end_step = -1;  // (again) a fault before the handover back finished: the same episode
    }
    if (open != nullptr) {
      open->max_age_steps = std::max(open->max_age_steps, age);
      if (open->fault_end_step < 0 && age <= loop) open->fault_end_step = k;
    }
    if (r.rig_mode != mode) {
      events.push_back(
          {{"time_s", r.time_s}, {"step", k}, {"from", mode_name(mode)}, {"to", mode_name(r.rig_mode)}});
      if (mode == 0 && r.rig_mode == 1 && open != nullptr && open->trip_step < 0) open->trip_step = k;
      if (r.rig_mode == 0 && mode == 2) {
        ++out.handovers;
        if (open != nullptr) {
          open->shore_step = k;
          open = nullptr;
        }
      }
      mode = r.rig_mode;
    }
    if (mode != 0) ++off_shore_steps;
    // Without the fallback an episode ends with its fault.
    if (open != nullptr && !meta.fallback && open->fault_end_step >= 0) open = nullptr;
  });
  out.fallback_s = static_cast<double>(off_shore_steps) * ts;
  out.watchdog_trips = out.episodes.size();
  json episodes = json::array();
  for (const SafetyEpisode& e : out.episodes) {
    episodes.push_back({{"start_time_s", static_cast<double>(e.over_step) * ts},
                        {"over_threshold_step", e.over_step},
                        {"trip_step", or_null(e.trip_step)},
                        {"detection_delay_steps", e.trip_step >= 0 ? json(e.trip_step - e.over_step) : json(nullptr)},
                        {"fault_end_step", or_null(e.fault_end_step)},
                        {"back_in_control_s", e.shore_step >= 0 && e.fault_end_step >= 0
                                                  ? json(static_cast<double>(e.shore_step - e.fault_end_step) * ts)
                                                  : json(nullptr)},
                        {"max_command_age_steps", e.max_age_steps}});
  }
  if (reader.count(Stream::kRigStatus) > 0) out.command_liveliness_lost = reader.rig_status().back().command_liveliness_lost;
  out.section = {{"fallback_enabled", meta.fallback},
                 {"watchdog_steps", meta.watchdog_steps >= 0 ? json(meta.watchdog_steps) : json(nullptr)},
                 {"forecast_steps", meta.forecast_steps},
                 {"watchdog_trips", out.watchdog_trips},
                 {"handovers", out.handovers},
                 {"time_on_fallback_s", out.fallback_s},
                 {"final_mode", mode_name(mode)},
                 {"max_command_age_steps", max_age},
                 {"command_liveliness_lost", out.command_liveliness_lost},
                 {"episodes", episodes},
                 {"mode_changes", events}};
  return out;
}

}  // namespace amb::monitor
