#pragma once
// `amb-design margin`: the exact delay margins of a controller (core/design/delay_margin.hpp).
//
//   amb-design margin --experiment configs/experiments/X.toml [--max-delay 40] [--mode fixed|matched|both]
//                     [--velocity-factor 0.67] [--speed-rpm 0] [--json out.json]
//     The experiment's controller (its linear_model()) on the rig's linear plant (rotor: the 92-state full
//     model (3.10) at --speed-rpm; beam: the design model (6.8)), ZOH at the rig's Ts, for loop delays
//     d = 1..max: spectral radius, stability, |S|max with its ISO 14839-3 zone, and the one-way cable
//     length (d - 1) Ts / 2 * velocity_factor * c. "fixed": the controller built once for the
//     experiment's loop delay; "matched": rebuilt with design_loop_delay_steps = d for each d.
//
//   amb-design margin --tpf tpf.mat [--delays-s 0:1e-5:2e-3] [--nodes 12] [--sample-rate-hz F]
//                     [--velocity-factor 0.67] [--json out.json]
//     The rightmost characteristic roots of x' = A x + B K e^{AD} x(t - D) (A, B, K of the TPF design)
//     over the delays, the first D where the rightmost real part reaches 0, and the LMI bound Dbar.
//     With --sample-rate-hz the margin is also given as a cable length (one computation sample off).
#include <string>
#include <vector>

namespace amb::tools {

struct MarginOptions {
  std::string experiment;                ///< --experiment
  std::string tpf_mat;                   ///< --tpf
  int max_delay_steps = 40;              ///< --max-delay, in [1, 1000]
  std::string mode = "both";             ///< --mode: fixed | matched | both
  double velocity_factor = 0.67;         ///< --velocity-factor, in (0, 1]
  double speed_rpm = 0.0;                ///< --speed-rpm (rotor full model), finite
  std::string json;                      ///< --json: write the results here ("" = no file)
  std::string delays_s = "0:1e-5:2e-3";  ///< --delays-s: "start:step:stop" or "d1,d2,..." (s)
  int nodes = 12;                        ///< --nodes: Chebyshev nodes of the collocation, in [2, 200]
  double sample_rate_hz = 0.0;           ///< --sample-rate-hz (TPF: for the cable length; 0 = not given)
};

/// Checks every option; throws amb::ConfigError naming the option and the value
/// ("--velocity-factor = 1.4: must be in (0, 1]").
void validate_margin_options(const MarginOptions& options);

/// "start:step:stop" (inclusive, up to rounding) or a comma-separated list; increasing, >= 0, finite,
/// at most 100000 values. Throws amb::ConfigError naming --delays-s and the value.
std::vector<double> parse_delays(const std::string& spec);

/// Runs the analysis, prints the table and the margins to stdout, writes the JSON if asked. Returns 0.
/// Throws amb::ConfigError for bad input (options, experiment, .mat, a controller without a linear
/// model); other exceptions for numerical failures.
int design_margin(const MarginOptions& options);

}  // namespace amb::tools
