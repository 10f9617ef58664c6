#pragma once
// The before / after table of an unbalance-regulation run (dissertation table 5.1): per channel, the pk-pk
// vibration, the pk-pk control voltage, their 1X and the AMB force's 1X in the window labelled
// `regulator_off` (before the regulator is switched on) and in `regulator_on` (settled, after it), and the
// ratio on / off of each (1: no change, 0.1: down to a tenth).
//
// summary.json carries it as `regulation`: null when the run has no such pair of windows, else
//   {off_window, on_window, channels{<ch>: {<q>_off, <q>_on, <q>_ratio}}}
// for q in vib_pkpk_m, vib_1x_m, ctl_pkpk_V, ctl_1x_V, force_1x_N (a ratio is null when its off value is 0).
#include <nlohmann/json.hpp>
#include <string>

namespace amb::monitor {

inline constexpr const char* kRegulatorOffWindow = "regulator_off";
inline constexpr const char* kRegulatorOnWindow = "regulator_on";

/// From the summary's windows array (as summary.json writes it).
nlohmann::json regulation_comparison(const nlohmann::json& windows);

/// The table as Markdown (report.md), or as aligned plain text (the table amb-sim and amb-run print), in um
/// and N (displacement_unit "m") or in urad and N m (the beam, "rad"). Empty for a null comparison.
std::string format_regulation_markdown(const nlohmann::json& regulation,
                                       const std::string& displacement_unit);
std::string format_regulation_text(const nlohmann::json& regulation, const std::string& displacement_unit);

}  // namespace amb::monitor
