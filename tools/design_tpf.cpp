#include "tools/design_tpf.hpp"

#include <spdlog/spdlog.h>

#include <exception>

#include "core/numerics/mat_file.hpp"
#include "core/tpf/tpf_conditions.hpp"
#include "core/util/error.hpp"

namespace amb::tools {

int design_tpf(const std::string& model_mat, const std::string& out_mat, const tpf::TpfOptions& options) {
  try {
    const numerics::StateSpace model = numerics::load_state_space(model_mat);
    if (model.is_discrete()) {
      throw ConfigError(model_mat + ": Ts = " + std::to_string(model.Ts) +
                        ": the TPF design needs a continuous model");
    }
    spdlog::info(
        "tpf: {} states, {} inputs from {}; start alpha0 = {}, omega0 = {}, D0 = {:.3g} s, h_step = {}",
        model.states(), model.inputs(), model_mat, options.alpha0, options.omega0, options.delay0_s,
        options.h_step0);
    const tpf::TpfDesign design =
        tpf::design_tpf_path_following(model.A, model.B, options, [](const tpf::TpfProgress& p) {
          spdlog::info(
              "tpf: [{} start] iteration {:4d} {} ({:5s}, {}) Dbar = {:.4e} s, alpha = {:.2f}, omega = "
              "{:.2f}, "
              "h_step = {:.3g}, {:3.0f}% done, ETA <= {:.0f} s",
              p.start, p.iteration, p.accepted ? "accepted" : "rejected", p.objective, p.sdp_status,
              p.delay_s, p.alpha, p.omega, p.h_step, 100.0 * p.fraction, p.eta_s);
        });
    spdlog::info(
        "tpf: kept the run from the '{}' start: {} iterations ({} accepted), stopped by {}; {} iterations "
        "in all, {:.1f} s",
        design.start, design.iterations, design.accepted, design.stop_reason, design.total_iterations,
        design.wall_time_s);
    if (!design.skipped_starts.empty()) spdlog::warn("tpf: start skipped: {}", design.skipped_starts);
    tpf::write_tpf_design(out_mat, design);

    // Check what was written, not what is in memory.
    const numerics::MatReader in(out_mat);
    double margin = 0.0;
    const bool ok =
        tpf::verify_tpf_conditions(in.matrix("A"), in.matrix("B"), in.matrix("W"), in.scalar("alpha"),
                                   in.scalar("omega"), in.scalar("Dbar"), &margin);
    if (!ok) {
      spdlog::error("tpf: {} fails the check of (4.9) (margin {:.3g})", out_mat, margin);
      return kExitRunFailed;
    }
    spdlog::info(
        "tpf: Dbar = {:.4e} s, alpha = {:.3f}, omega = {:.3f}; (4.9) holds (relative margin {:.2e}); "
        "wrote {}",
        design.delay_s, design.alpha, design.omega, margin, out_mat);
    return 0;
  } catch (const ConfigError& e) {
    spdlog::error("tpf: {}", e.what());
    return kExitBadInput;
  }
}

}  // namespace amb::tools
