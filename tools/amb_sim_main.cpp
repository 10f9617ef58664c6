// amb-sim: one experiment in one process (plant + cable + controller, lockstep), writing the same run
// folder as amb-run. The reference that a distributed lockstep run reproduces bit for bit.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>

#include "core/monitor/run_folder.hpp"
#include "core/sim/experiment.hpp"
#include "core/sim/sim_runner.hpp"
#include "core/util/error.hpp"
#include "tools/run_table.hpp"

int main(int argc, char** argv) {
  CLI::App app{"amb-sim: run an experiment in one process (lockstep reference)"};
  std::string experiment_file, out_dir;
  bool no_plots = false;
  app.add_option("experiment", experiment_file, "experiment TOML file")->required();
  app.add_option("--out", out_dir, "run folder (default runs/<experiment name>)");
  app.add_flag("--no-plots", no_plots, "skip the PNG plots");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : amb::kExitBadInput;
  }
  try {
    const auto exp = amb::sim::load_experiment(experiment_file);
    if (exp.mode != "lockstep") spdlog::warn("amb-sim always runs lockstep; mode = \"{}\" is ignored", exp.mode);
    const std::filesystem::path out = out_dir.empty() ? std::filesystem::path("runs") / exp.name : std::filesystem::path(out_dir);
    std::filesystem::create_directories(out);
    {
      std::ofstream(out / "config.resolved.toml") << amb::sim::resolved_toml(exp);
    }
    spdlog::info("amb-sim {}: {} steps of {:.6g} s, loop delay {} samples", exp.name, exp.steps, exp.sample_time_s,
                 exp.loop_steps);
    const auto outcome = amb::sim::run_lockstep_sim(exp, out / "log.h5", [](double f) {
      spdlog::info("progress {:3.0f}%", 100.0 * f);
    });
    spdlog::info("simulated {:.3f} s in {:.3f} s wall ({:.1f} simulated s per wall s)",
                 static_cast<double>(outcome.steps) * exp.sample_time_s, outcome.wall_s,
                 static_cast<double>(outcome.steps) * exp.sample_time_s / outcome.wall_s);
    if (outcome.solver_failed) spdlog::error("{}", outcome.solver_error);
    amb::monitor::RunExtras extras;
    extras.make_plots = !no_plots;
    extras.summary_extra["producer"] = "amb-sim";
    extras.summary_extra["wall_s"] = outcome.wall_s;
    if (outcome.solver_failed) extras.summary_extra["failure"] = outcome.solver_error;
    const auto summary = amb::monitor::write_run_folder((out / "log.h5").string(), out.string(), extras);
    amb::tools::print_result_table(summary);
    if (outcome.solver_failed) return amb::kExitRunFailed;
    return summary.value("ok", false) ? 0 : amb::kExitRunFailed;
  } catch (const amb::ConfigError& e) {
    spdlog::error("{}", e.what());
    return amb::kExitBadInput;
  } catch (const std::exception& e) {
    spdlog::error("amb-sim: {}", e.what());
    return amb::kExitRunFailed;
  }
}
