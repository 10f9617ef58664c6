#pragma once
// `amb-design model --rig RIG.toml --out DIR` (docs/architecture.md section 8): writes the rotor models as .mat files
// and prints the model report. The work is done by amb::rotor::export_design_models
// (core/rotor/model_export.hpp), which returns the report for tests.
#include <string>

namespace amb::tools {

/// Prints the report to stdout and returns 0; on bad input prints the error to stderr and returns
/// amb::kExitBadInput (2); on any other failure returns amb::kExitRunFailed (1).
int design_model(const std::string& rig_toml, const std::string& out_dir);

}  // namespace amb::tools
