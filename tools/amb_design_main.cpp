// amb-design: offline design tools.
//   amb-design model --rig RIG.toml --out DIR             build and export the rotor models (.mat) and report
//   amb-design tpf --model design.mat --out tpf.mat       TPF by LMI path-following (dissertation 5.1.1)
//   amb-design margin --experiment X.toml | --tpf tpf.mat  exact delay margins (tools/design_margin.hpp)
//   amb-design regulator --experiment X.toml --out r.mat  the unbalance regulator (tools/design_regulator.hpp)
//   amb-design fallback --rig-file R.toml [--from R0.toml]  the rig's fallback gains at its rate
//                                                            (tools/design_fallback.hpp)
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "core/util/error.hpp"
#include "tools/design_fallback.hpp"
#include "tools/design_margin.hpp"
#include "tools/design_model.hpp"
#include "tools/design_regulator.hpp"
#include "tools/design_tpf.hpp"

int main(int argc, char** argv) {
  CLI::App app{"amb-design: build models and synthesize controllers offline"};
  app.require_subcommand(1);
  std::string rig, out_dir, model, out_mat;
  amb::tpf::TpfOptions tpf;
  auto* model_cmd =
      app.add_subcommand("model", "export full, gain-delay, design, amplifier, sensor and FE models as .mat");
  model_cmd->add_option("--rig", rig, "rig description (configs/rigs/rotor.toml)")->required();
  model_cmd->add_option("--out", out_dir, "output folder")->required();
  auto* tpf_cmd = app.add_subcommand("tpf", "truncated predictor feedback by LMI path-following");
  tpf_cmd->add_option("--model", model, "design model .mat (A, B)")->required();
  tpf_cmd->add_option("--out", out_mat, "output .mat (W, K, alpha, omega, Dbar, A, B, path)")->required();
  tpf_cmd->add_option("--alpha0", tpf.alpha0, "initial alpha")->capture_default_str();
  tpf_cmd->add_option("--omega0", tpf.omega0, "initial omega, rad/s")->capture_default_str();
  tpf_cmd->add_option("--delay0-s", tpf.delay0_s, "initial delay bound D0, s")->capture_default_str();
  tpf_cmd->add_option("--h-step", tpf.h_step0, "initial step bound h_step")->capture_default_str();
  tpf_cmd->add_option("--max-iterations", tpf.max_iterations, "iteration limit")->capture_default_str();
  amb::tools::MarginOptions margin;
  auto* margin_cmd =
      app.add_subcommand("margin", "exact loop-delay margin of a controller, or DDE roots of a TPF design");
  margin_cmd->add_option("--experiment", margin.experiment,
                         "experiment file: its controller on the rig's linear plant");
  margin_cmd->add_option("--tpf", margin.tpf_mat,
                         "TPF design .mat (A, B, K, Dbar): roots of x' = Ax + BKe^{AD}x(t-D)");
  margin_cmd->add_option("--max-delay", margin.max_delay_steps, "largest loop delay scanned, samples")
      ->capture_default_str();
  margin_cmd->add_option("--mode", margin.mode, "fixed | matched | both")->capture_default_str();
  margin_cmd->add_option("--velocity-factor", margin.velocity_factor, "cable velocity factor (fibre 0.67)")
      ->capture_default_str();
  margin_cmd->add_option("--speed-rpm", margin.speed_rpm, "rotor speed of the full model")
      ->capture_default_str();
  margin_cmd->add_option("--json", margin.json, "write the results as JSON");
  margin_cmd->add_option("--delays-s", margin.delays_s, "TPF delays: start:step:stop or d1,d2,...")
      ->capture_default_str();
  margin_cmd->add_option("--nodes", margin.nodes, "TPF: Chebyshev collocation nodes")->capture_default_str();
  margin_cmd->add_option("--sample-rate-hz", margin.sample_rate_hz,
                         "TPF: sample rate for the cable length (0: none)");
  std::string regulator_experiment, regulator_out;
  auto* regulator_cmd = app.add_subcommand(
      "regulator", "unbalance regulator of an experiment's [controller.regulator] (sections 4.2, 5.2)");
  regulator_cmd->add_option("--experiment", regulator_experiment, "experiment file")->required();
  regulator_cmd->add_option("--out", regulator_out, "output .mat (Pi, Gam, M, Kx, Kw, ...)")->required();
  amb::tools::FallbackDesignOptions fallback;
  auto* fallback_cmd = app.add_subcommand("fallback", "the rig's local fallback gains at its rig file's sample rate");
  fallback_cmd->add_option("--rig-file", fallback.rig_file, "the rig file (its sample_rate_hz)")->required();
  fallback_cmd->add_option("--from", fallback.start_from, "start from this rig file's [fallback] (default: its own)");
  fallback_cmd->add_option("--max-evaluations", fallback.max_evaluations, "closed-loop evaluations at most")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : amb::kExitBadInput;
  }
  try {
    if (*model_cmd) return amb::tools::design_model(rig, out_dir);
    if (*tpf_cmd) return amb::tools::design_tpf(model, out_mat, tpf);
    if (*margin_cmd) return amb::tools::design_margin(margin);
    if (*regulator_cmd) return amb::tools::design_regulator(regulator_experiment, regulator_out);
    if (*fallback_cmd) return amb::tools::design_fallback(fallback);
  } catch (const amb::ConfigError& e) {
    spdlog::error("{}", e.what());
    return amb::kExitBadInput;
  } catch (const std::exception& e) {
    spdlog::error("amb-design: {}", e.what());
    return amb::kExitRunFailed;
  }
  return amb::kExitBadInput;
}
