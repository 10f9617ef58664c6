#include "tools/design_regulator.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

#include "core/design/controller_factory.hpp"
#include "core/design/unbalance_regulator.hpp"
#include "core/experiment/experiment.hpp"
#include "core/util/error.hpp"

namespace amb::tools {

int design_regulator(const std::string& experiment_file, const std::string& out_mat) {
  try {
    const experiment::Experiment e = experiment::load_experiment(experiment_file);
    const auto& reg = e.controller.regulator;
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
