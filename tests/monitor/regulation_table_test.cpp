// The before / after table of a regulation run (table 5.1) from a summary's windows.
#include "core/monitor/regulation_table.hpp"

#include <gtest/gtest.h>

namespace amb::monitor {
namespace {

using nlohmann::json;

json window(const std::string& label, double vib_1x_m, double ctl_1x_V, double force_1x_N) {
  json c = {{"vib_pkpk_m", 2.0 * vib_1x_m},
            {"vib_1x_m", vib_1x_m},
            {"ctl_pkpk_V", 2.0 * ctl_1x_V},
            {"ctl_1x_V", ctl_1x_V},
            {"force_1x_N", force_1x_N}};
  return {{"label", label}, {"channels", {{"NDEX", c}, {"DEX", c}}}};
}

TEST(RegulationTable, RatiosOfTheOnWindowToTheOffWindow) {
  const json windows =
      json::array({window("lift_off", 9e-6, 1.0, 9.0), window("regulator_off", 2e-6, 0.04, 10.0),
                   window("regulator_on", 1e-8, 0.01, 0.0)});
  const json r = regulation_comparison(windows);
  ASSERT_TRUE(r.is_object());
  EXPECT_EQ(r["off_window"], "regulator_off");
  const json& c = r["channels"]["NDEX"];
  EXPECT_DOUBLE_EQ(c["vib_1x_m_off"].get<double>(), 2e-6);
  EXPECT_DOUBLE_EQ(c["vib_1x_m_on"].get<double>(), 1e-8);
  EXPECT_NEAR(c["vib_1x_m_ratio"].get<double>(), 0.005, 1e-15);
  EXPECT_NEAR(c["ctl_1x_V_ratio"].get<double>(), 0.25, 1e-15);
  EXPECT_NEAR(c["force_1x_N_ratio"].get<double>(), 0.0, 1e-15);
  const std::string text = format_regulation_text(r, "m");
  EXPECT_NE(text.find("NDEX   vib 1X (um)"), std::string::npos) << text;
  EXPECT_NE(text.find("0.5 %"), std::string::npos) << text;
  EXPECT_NE(format_regulation_markdown(r, "rad").find("| DEX | tilt 1X (urad) | 2 | 0.01 | 0.5 % |"),
            std::string::npos)
      << format_regulation_markdown(r, "rad");
}

TEST(RegulationTable, NullWithoutBothWindowsAndNoRatioOverZero) {
  EXPECT_TRUE(regulation_comparison(json::array({window("regulator_off", 1e-6, 0.1, 1.0)})).is_null());
  EXPECT_TRUE(regulation_comparison(json::array()).is_null());
  EXPECT_EQ(format_regulation_text(nullptr, "m"), "");
  const json r = regulation_comparison(
      json::array({window("regulator_off", 0.0, 0.1, 1.0), window("regulator_on", 1e-6, 0.1, 1.0)}));
  EXPECT_TRUE(r["channels"]["DEX"]["vib_1x_m_ratio"].is_null());
}

}  // namespace
}  // namespace amb::monitor
