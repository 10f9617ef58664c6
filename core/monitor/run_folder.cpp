// The run folder writer: the summary (run_summary.hpp), the plots (run_plots.hpp) and the report
// (run_report.hpp) from one pass over the log; definitions of every number in run_folder.hpp.
#include "core/monitor/run_folder.hpp"

#include <filesystem>
#include <fstream>
#include <optional>

#include "core/monitor/run_plots.hpp"
#include "core/monitor/run_report.hpp"
#include "core/monitor/run_summary.hpp"
#include "core/util/error.hpp"

namespace amb::monitor {

namespace fs = std::filesystem;
using nlohmann::json;

json write_run_folder(const std::string& log_h5, const std::string& out_dir, const RunExtras& extras) {
  SampleLogReader reader(log_h5);
  const RunDescription run = describe_run(reader, log_h5);

  std::error_code ec;
  fs::create_directories(fs::path(out_dir) / "plots", ec);
  if (ec) throw ConfigError("run folder " + out_dir + ": cannot create it: " + ec.message());
  const std::string plots_dir = (fs::path(out_dir) / "plots").string();

  std::optional<PlotData> plot_data;
  if (extras.make_plots) plot_data.emplace(plots_dir, run, extras);
  const RunSummary rs = summarize_run(reader, run, extras, [&plot_data](const Frame& f) {
    if (plot_data) plot_data->add(f);
  });
  Plots plots;
  if (plot_data) {
    plot_data->close();
    plots = make_plots(plots_dir, run, rs, plot_data->coils(), extras);
  }

  json summary = rs.summary;
  summary["plots_ok"] = plots.ok;
  summary["plots_terminal"] = plots.terminal;
  if (!plots.note.empty()) summary["plots_note"] = plots.note;
  summary["plots"] = plots.files;
  for (const auto& [k, v] : extras.summary_extra.items()) summary[k] = v;

  {
    std::ofstream o(fs::path(out_dir) / "summary.json");
    if (!o) throw ConfigError("run folder " + out_dir + ": cannot write summary.json");
    o << summary.dump(2) << "\n";
  }
  const fs::path resolved = fs::path(out_dir) / "config.resolved.toml";
  if (!run.meta.config_toml.empty() && !fs::exists(resolved)) {
    std::ofstream o(resolved);
    o << run.meta.config_toml;
  }
  {
    std::ofstream o(fs::path(out_dir) / "report.md");
    if (!o) throw ConfigError("run folder " + out_dir + ": cannot write report.md");
    o << format_report(run, rs, summary, plots);
  }
  return summary;
}

}  // namespace amb::monitor
