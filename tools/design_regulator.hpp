#pragma once
// `amb-design regulator --experiment X.toml --out regulator.mat`: the unbalance regulator of an experiment's
// [controller.regulator] (core/design/unbalance_regulator.hpp), designed as amb-shore designs it, written as
// a .mat with the solution of the regulator equations (4.13) and its residual.
#include <string>

namespace amb::tools {

/// Returns 0 on success, amb::kExitBadInput (2) for bad input (the experiment, its regulator keys, no
/// solution of (4.13): the reason is logged), amb::kExitRunFailed (1) when the observer is not stable or the
/// residual of (4.13) is above 1e-8.
int design_regulator(const std::string& experiment_file, const std::string& out_mat);

}  // namespace amb::tools
