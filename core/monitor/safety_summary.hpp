#pragma once
// Who held the rig, step by step: summary.json's `safety` section, from the rig's truth stream (its
// rig_mode and the newest valid command it had, newest_from_step) and the log's [safety] settings.
// Part of summarize_run; the report's "Safety" section prints it.
//
// With k the step of a truth record, the age is k - newest_from_step (k + 1 before any command) and the
// watchdog's threshold is meta.watchdog_steps. An episode starts at the first step whose age passes the
// threshold:
//   detection delay = the step the rig's mode left "shore" minus the episode's first step, in samples;
//   fault end       = the first step after the trip whose age is within the loop delay again;
//   back in control = the step the mode returned to "shore" minus the fault end, in seconds.
// Mode changes are listed as events (time_s, step, from, to). command_liveliness_lost counts the DDS
// Liveliness events of the rig's command reader (amb-link's process gone or silent for its 1 s lease).
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "core/monitor/sample_log.hpp"

namespace amb::monitor {

struct SafetyEpisode {
  std::int64_t over_step = -1;     // first step with the age past the threshold
  std::int64_t trip_step = -1;     // the mode left "shore" (-1: never, e.g. the fallback is off)
  std::int64_t fault_end_step = -1;
  std::int64_t shore_step = -1;    // control back with the shore (-1: not within the log)
  std::int64_t max_age_steps = 0;
};

struct SafetySummary {
  nlohmann::json section;  // summary.json's `safety`
  std::uint64_t watchdog_trips = 0;  // episodes: the age passed the threshold (with or without a fallback)
  std::uint64_t handovers = 0;
  double fallback_s = 0.0;  // time on the fallback or in a handover blend
  // DDS Liveliness: times the rig's reader declared a command writer (amb-link's) not alive, from the rig's
  // last status (0 without one).
  std::uint64_t command_liveliness_lost = 0;
  std::vector<SafetyEpisode> episodes;
};

/// Empty when the log has no rig_mode in its truth stream (written before the supervisor).
std::optional<SafetySummary> summarize_safety(const SampleLogReader& reader, const LogMetadata& meta,
                                              std::size_t read_block_records = 65536);

}  // namespace amb::monitor
