#pragma once
// The result table that amb-sim and amb-run print at the end of a run.
#include <nlohmann/json.hpp>

namespace amb::tools {

/// Prints one row per window and channel: vibration 0-pk, pk-pk, 1X, control pk-pk, plus the verdicts.
void print_result_table(const nlohmann::json& summary);

}  // namespace amb::tools
