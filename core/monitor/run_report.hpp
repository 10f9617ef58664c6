#pragma once
// The run folder's report.md: the summary's verdicts, the per-window tables, the streams, the events (the
// first 100) and the plots, as Markdown. Part of write_run_folder.
#include <nlohmann/json.hpp>
#include <string>

#include "core/monitor/run_plots.hpp"
#include "core/monitor/run_summary.hpp"

namespace amb::monitor {

/// The text of report.md. `summary` is summary.json as written (duration and the largest measured delay
/// are read from it); the rest comes from `rs` and `plots`.
std::string format_report(const RunDescription& run, const RunSummary& rs, const nlohmann::json& summary,
                          const Plots& plots);

}  // namespace amb::monitor
