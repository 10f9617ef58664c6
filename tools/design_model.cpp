#include "tools/design_model.hpp"

#include <cstdio>
#include <exception>

#include "core/rotor/model_export.hpp"
#include "core/util/error.hpp"

namespace amb::tools {

int design_model(const std::string& rig_toml, const std::string& out_dir) {
  try {
    const std::string report = rotor::export_design_models(rig_toml, out_dir);
    std::fputs(report.c_str(), stdout);
    return 0;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "amb-design model: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "amb-design model: %s\n", e.what());
    return kExitRunFailed;
  }
}

}  // namespace amb::tools
