#pragma once
// How the rig put the rotor (or the beam) down: summary.json's `landing` section, from the log's landing
// rows (the /landing dataset: truth rows with landing_phase set, core/safety/rig_supervisor.hpp). The
// landing lies outside every judged window: its contacts are counted here, apart from the experiment's
// touchdowns, and its peak contact force is its own figure. Part of summarize_run; the report's "Landing"
// section prints it.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/monitor/sample_log.hpp"

namespace amb::monitor {

struct LandingSummary {
  nlohmann::json section;  // summary.json's `landing`
  std::string reason;      // "end_of_run" | "signal" | "cannot_hold" | "command" | "hardware"
  bool landed = false;     // its last phase was reached
  bool early = false;      // it began before the experiment's last step
  double start_s = 0.0;
  std::uint64_t rows_within_run = 0;  // landing rows of steps inside the experiment (missing from /truth)
  double peak_contact_force_N = 0.0;  // beam: N m
  std::uint32_t contacts = 0;
};

/// Empty when the log has no landing rows (the landing was off, or the log predates it).
std::optional<LandingSummary> summarize_landing(const SampleLogReader& reader, const LogMetadata& meta);

/// The name of a kLandingPhase* / kLandingReason* value.
const char* landing_phase_name(std::uint32_t phase);
const char* landing_reason_name(std::uint32_t reason);

}  // namespace amb::monitor
