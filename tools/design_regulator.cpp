#include "tools/design_regulator.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

#include "core/design/controller_factory.hpp"
#include "core/design/unbalance_regulator.hpp"
#include "core/experiment/experiment.hpp"
#include "core/util/error.hpp"

namespace amb::tools {
namespace {

/// The time-varying regulator: the normal form, K_r's gradient method and the observer's schedule.
int design_dre(const experiment::Experiment& e, const std::string& out_mat) {
  const auto& reg = e.controller.regulator;
  const control::DreRegulatorResult r = control::design_experiment_dre_regulator(e);
  const auto& nf = r.normal_form;
  std::string rd;
  for (int v : nf.relative_degree) rd += (rd.empty() ? "" : ",") + std::to_string(v);
  spdlog::info("regulator: method {}, target {}, speeds {} .. {} rpm, loop delay {} samples; plant {} states",
               reg.method, reg.target, reg.min_speed_rpm, reg.max_speed_rpm, r.design.L,
               r.problem.plant.states());
  spdlog::info("regulator: normal form: relative degree ({}), zero dynamics {} states, {} anti-stable", rd,
               nf.zero_dynamics(), nf.anti_stable);
  if (nf.anti_stable > 0) {
    spdlog::info(
        "regulator: K_r by the unified gradient method: {} iterations, J1 {:.4e} (start {:.4e}), "
        "scale-free gradient {:.2e}{}",
        r.kr.iterations, r.kr.J1, r.kr.J1_start, r.kr.gradient, r.kr.converged ? "" : " (not converged)");
  }
  spdlog::info(
      "regulator: F's eigenvectors' condition {:.3e}; scheduled observer's worst spectral radius {:.6f}",
      r.mode_conditioning, r.worst_observer_radius);
  control::write_dre_design(out_mat, r);
  spdlog::info("regulator: wrote {}", out_mat);
  return 0;
}

}  // namespace

int design_regulator(const std::string& experiment_file, const std::string& out_mat) {
  try {
    const experiment::Experiment e = experiment::load_experiment(experiment_file);
    const auto& reg = e.controller.regulator;
    if (control::uses_dre_regulator(e)) return design_dre(e, out_mat);
    const control::UnbalanceRegulatorResult r = control::design_experiment_regulator(e);
    const int L = r.design.L;
    spdlog::info(
        "regulator: target {}, design speed {} rpm, loop delay {} samples, {} predictor; plant {} states, "
        "exosystem {} states",
        reg.target, reg.design_speed_rpm, L, r.design.Kb.size() > 0 ? "full" : "truncated", r.plant.states(),
        r.design.Sd.rows());
    spdlog::info("regulator: (4.13) residual {:.3e}, conditioning {:.3e}; observer spectral radius {:.6f}",
                 r.residual, r.conditioning, r.observer_spectral_radius);
    control::write_regulator_design(out_mat, r);
    spdlog::info("regulator: wrote {}", out_mat);
    if (!(r.observer_spectral_radius < 1.0) || !(r.residual < 1e-8)) {
      spdlog::error("regulator: the observer is not stable or (4.13) is not solved to 1e-8");
      return kExitRunFailed;
    }
    return 0;
  } catch (const ConfigError& e) {
    spdlog::error("regulator: {}", e.what());
    return kExitBadInput;
  }
}

}  // namespace amb::tools
