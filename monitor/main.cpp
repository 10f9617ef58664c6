// amb-monitor: headless logging of every stream, orbits and vibration levels against the standards.
//   amb-monitor --config EXP.toml --out DIR      (live, started by amb-run)
//   amb-monitor --replay LOG.h5 [--out DIR]      (recompute every metric and plot from a log)
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <filesystem>

#include "core/dds/process_main.hpp"
#include "core/monitor/run_folder.hpp"
#include "monitor/monitor_app.hpp"
#include "core/util/error.hpp"
#include "tools/run_table.hpp"

int main(int argc, char** argv) {
  return amb::dds::process_main(
      argc, argv, "amb-monitor: logs, orbits, vibration levels and standards",
      [](const amb::dds::ProcessArgs& a) {
        if (!a.replay.empty()) {
          if (!std::filesystem::exists(a.replay)) throw amb::ConfigError("--replay: " + a.replay + ": file not found");
          const std::string out = a.out.empty() ? std::filesystem::path(a.replay).parent_path().string() : a.out;
          amb::monitor::RunExtras extras;
          extras.summary_extra["producer"] = "amb-monitor --replay";
          const auto summary = amb::monitor::write_run_folder(a.replay, out.empty() ? "." : out, extras);
          amb::tools::print_result_table(summary);
          return 0;
        }
        const auto e = amb::experiment::load_experiment(a.config);
        const std::string out = a.out.empty() ? (std::filesystem::path("runs") / e.name).string() : a.out;
        amb::monitorapp::MonitorApp app(e, a.partition, out, a.resumed);
        return app.run();
      },
      [](CLI::App& app, amb::dds::ProcessArgs& a) {
        app.add_option("--out", a.out, "run folder (default runs/<experiment name>)");
        app.add_option("--replay", a.replay, "recompute the run folder from LOG.h5 (offline)");
        app.add_option("--resumed", a.resumed,
                       "restart N of this run's monitor (amb-run's [run] restart): keeps the log of the one "
                       "that died as log.partN.h5 and logs on")
            ->check(CLI::Range(1, 100));
      });
}
