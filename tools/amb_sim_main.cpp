// amb-sim: one experiment in one process (plant + cable + controller, lockstep), writing the same run
// folder as amb-run. The reference that a distributed lockstep run reproduces bit for bit.
//
//   amb-sim EXPERIMENT.toml [--out DIR] [--no-plots]
//   amb-sim EXPERIMENT.toml --sweep-loop-delays 1:20 [--velocity-factor 0.67] [--out DIR]
//
// The sweep runs the experiment once per loop delay d (the cable replaced by fixed delays, see
// experiment::with_loop_delay) into DIR/loop_<d>, and reports per d whether the rotor levitated (the run
// completed, stable, and in every judged window the oscillation (half the pk-pk vibration, so that a
// static gravity sag does not count) below --settled-um, default 25 um = 0.1 Cmin: a loop that only holds a
// limit cycle has not levitated) and the longest cable (km of
// fibre, both directions, at the velocity factor) up to which every shorter one levitated too. It writes
// DIR/sweep.json and DIR/sweep.md (default DIR: runs/<name>_sweep).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/monitor/run_folder.hpp"
#include "core/experiment/experiment.hpp"
#include "tools/sim_runner.hpp"
#include "core/util/error.hpp"
#include "tools/run_table.hpp"

namespace {

/// One lockstep run into `out`; returns the summary (with "failure" when the plant failed).
nlohmann::json run_one(const amb::experiment::Experiment& exp, const std::filesystem::path& out, bool plots,
                       bool progress) {
  std::filesystem::create_directories(out);
  std::ofstream(out / "config.resolved.toml") << amb::experiment::resolved_toml(exp);
  const auto outcome = amb::sim::run_lockstep_sim(exp, out / "log.h5", [progress](double f) {
    if (progress) spdlog::info("progress {:3.0f}%", 100.0 * f);
  });
  if (progress) {
    spdlog::info("simulated {:.3f} s in {:.3f} s wall ({:.1f} simulated s per wall s)",
                 static_cast<double>(outcome.steps) * exp.sample_time_s, outcome.wall_s,
                 static_cast<double>(outcome.steps) * exp.sample_time_s / outcome.wall_s);
  }
  if (outcome.solver_failed) spdlog::error("{}", outcome.solver_error);
  amb::monitor::RunExtras extras;
  extras.make_plots = plots;
  extras.summary_extra["producer"] = "amb-sim";
  extras.summary_extra["wall_s"] = outcome.wall_s;
  if (outcome.solver_failed) extras.summary_extra["failure"] = outcome.solver_error;
  if (outcome.truth_exosystem_residual >= 0.0) {
    extras.summary_extra["state_feedback"] = {{"exosystem_residual", outcome.truth_exosystem_residual},
                                              {"gravity_residual", outcome.truth_gravity_residual}};
    if (progress) {
      spdlog::info(
          "state feedback on the plant's truth: unbalance as bearing-plane forces to {:.2e}, gravity "
          "as an input disturbance to {:.2e} (relative residuals)",
          outcome.truth_exosystem_residual, outcome.truth_gravity_residual);
    }
  }
  return amb::monitor::write_run_folder((out / "log.h5").string(), out.string(), extras);
}

int run_sweep(const std::string& file, const std::string& range, const std::string& out_dir, double vf,
              int stop_after, double settled_m) {
  int from = 0, to = 0;
  char colon = 0;
  std::istringstream in(range);
  if (!(in >> from >> colon >> to) || colon != ':' || from < 1 || to < from || to > 1000 || !in.eof()) {
    throw amb::ConfigError("--sweep-loop-delays = \"" + range +
                           "\": expected FROM:TO with 1 <= FROM <= TO <= 1000");
  }
  if (!(settled_m > 0.0))
    throw amb::ConfigError("--settled-um = " + std::to_string(settled_m * 1e6) + ": must be > 0");
  if (!(vf > 0.0 && vf <= 1.0))
    throw amb::ConfigError("--velocity-factor = " + std::to_string(vf) + ": must be in (0, 1]");
  const auto base = amb::experiment::load_experiment(file);
  const std::filesystem::path out = out_dir.empty() ? std::filesystem::path("runs") / (base.name + "_sweep")
                                                    : std::filesystem::path(out_dir);
  constexpr double kLight_km_s = 299792.458;
  nlohmann::json rows = nlohmann::json::array();
  int longest = 0, fails_in_a_row = 0;
  bool all_so_far = true;
  std::ostringstream md;
  md << "# Delay sweep: " << base.name
     << "\n\n| loop delay (samples) | loop delay (us) | cable both ways (km) | "
     << "levitated | stable | max 0-pk judged (um) | max pk-pk/2 judged (um) | note "
        "|\n|---|---|---|---|---|---|---|---|\n";
  std::printf("%-6s %-10s %-12s %-10s %-8s %s\n", "d", "delay_us", "cable_km", "levitated", "stable",
              "0-pk_um");
  for (int d = from; d <= to; ++d) {
    const auto e = amb::experiment::with_loop_delay(base, d);
    const nlohmann::json s = run_one(e, out / ("loop_" + std::to_string(d)), false, false);
    double max0pk = 0.0, max_osc = 0.0;  // 0-pk from the centre; oscillation = half the pk-pk
    const nlohmann::json windows = s.value("windows", nlohmann::json::array());
    for (const auto& w : windows) {
      if (!w.value("judged", true)) continue;
      if (!w.contains("channels")) continue;
      for (const auto& c : w["channels"]) {
        max0pk = std::max(max0pk, c.value("vib_0pk_m", 0.0));
        max_osc = std::max(max_osc, 0.5 * c.value("vib_pkpk_m", 0.0));
      }
    }
    const bool failed = s.contains("failure");
    const bool stable = s.value("stable", false);
    const bool levitated = !failed && stable && max_osc <= settled_m;
    const double delay_s = d * base.sample_time_s;
    const double km = (d - 1) * base.sample_time_s * kLight_km_s * vf;
    if (levitated && all_so_far) longest = d;
    all_so_far = all_so_far && levitated;
    fails_in_a_row = levitated ? 0 : fails_in_a_row + 1;
    rows.push_back({{"loop_delay_steps", d},
                    {"loop_delay_s", delay_s},
                    {"cable_km_both_ways", km},
                    {"levitated", levitated},
                    {"stable", stable},
                    {"max_0pk_judged_m", max0pk},
                    {"failure", failed ? s["failure"].get<std::string>() : ""}});
    std::printf("%-6d %-10.0f %-12.1f %-10s %-8s %-9.2f %.2f\n", d, delay_s * 1e6, km,
                levitated ? "yes" : "NO", stable ? "yes" : "no", max0pk * 1e6, max_osc * 1e6);
    std::fflush(stdout);
    md << "| " << d << " | " << std::lround(delay_s * 1e6) << " | " << std::lround(km) << " | "
       << (levitated ? "yes" : "**no**") << " | " << (stable ? "yes" : "no") << " | " << max0pk * 1e6 << " | "
       << max_osc * 1e6 << " | " << (failed ? "plant failed" : "") << " |\n";
    if (stop_after > 0 && fails_in_a_row >= stop_after) break;
  }
  const double longest_km = longest > 0 ? (longest - 1) * base.sample_time_s * kLight_km_s * vf : 0.0;
  md << "\nLevitated: the run completed, stable, every judged window below " << settled_m * 1e6
     << " um 0-pk.\n";
  md << "\nLongest cable over which every shorter one also levitated: **" << std::lround(longest_km)
     << " km** of cable in total (loop delay " << longest << " samples, velocity factor " << vf << ").\n";
  nlohmann::json j{{"experiment", base.name},
                   {"controller", base.controller.kind},
                   {"velocity_factor", vf},
                   {"longest_levitated_loop_delay_steps", longest},
                   {"longest_cable_km_both_ways", longest_km},
                   {"rows", rows}};
  std::ofstream(out / "sweep.json") << j.dump(2) << "\n";
  std::ofstream(out / "sweep.md") << md.str();
  std::printf("longest cable (both ways) with levitation: %.0f km (loop delay %d samples); %s\n", longest_km,
              longest, (out / "sweep.md").string().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"amb-sim: run an experiment in one process (lockstep reference)"};
  std::string experiment_file, out_dir;
  bool no_plots = false;
  std::string sweep;
  double velocity_factor = 0.67;
  int stop_after = 3;
  double settled_um = 25.0;
  app.add_option("experiment", experiment_file, "experiment TOML file")->required();
  app.add_option("--out", out_dir, "run folder (default runs/<experiment name>)");
  app.add_flag("--no-plots", no_plots, "skip the PNG plots");
  std::vector<std::string> overlays;
  app.add_option("--overlay", overlays,
                 "partial experiment file merged onto the experiment (a fault of configs/faults/); repeatable");
  app.add_option("--sweep-loop-delays", sweep, "FROM:TO: run once per loop delay in samples (delay sweep)");
  app.add_option("--velocity-factor", velocity_factor, "sweep: cable velocity factor for the km column")
      ->capture_default_str();
  app.add_option(
         "--settled-um", settled_um,
         "sweep: levitated = stable and every judged window's oscillation (pk-pk / 2) below this (0.1 Cmin)")
      ->capture_default_str();
  app.add_option("--stop-after", stop_after, "sweep: stop after this many delays in a row that fail")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : amb::kExitBadInput;
  }
  try {
    if (!sweep.empty())
      return run_sweep(experiment_file, sweep, out_dir, velocity_factor, stop_after, settled_um * 1e-6);
    const auto exp = amb::experiment::load_experiment(
        experiment_file, std::vector<std::filesystem::path>(overlays.begin(), overlays.end()));
    if (exp.mode != "lockstep")
      spdlog::warn("amb-sim always runs lockstep; mode = \"{}\" is ignored", exp.mode);
    const std::filesystem::path out =
        out_dir.empty() ? std::filesystem::path("runs") / exp.name : std::filesystem::path(out_dir);
    spdlog::info("amb-sim {}: {} steps of {:.6g} s, loop delay {} samples", exp.name, exp.steps,
                 exp.sample_time_s, exp.loop_steps);
    const auto summary = run_one(exp, out, !no_plots, true);
    amb::tools::print_result_table(summary);
    if (summary.contains("failure")) return amb::kExitRunFailed;
    return summary.value("ok", false) ? 0 : amb::kExitRunFailed;
  } catch (const amb::ConfigError& e) {
    spdlog::error("{}", e.what());
    return amb::kExitBadInput;
  } catch (const std::exception& e) {
    spdlog::error("amb-sim: {}", e.what());
    return amb::kExitRunFailed;
  }
}
