#include "tools/run_table.hpp"

#include <cstdio>
#include <string>

#include "core/monitor/regulation_table.hpp"

namespace amb::tools {

void print_result_table(const nlohmann::json& s) {
  const bool beam = s.value("rig", "") == "beam";
  const char* unit = beam ? "mrad" : "um";
  const double scale = beam ? 1e3 : 1e6;
  std::printf("\n%s (%s, %s): ok=%s stable=%s touchdowns=%d samples %lld/%lld gaps=%lld\n",
              s.value("name", "").c_str(), s.value("rig", "").c_str(), s.value("mode", "").c_str(),
              s.value("ok", false) ? "true" : "false", s.value("stable", false) ? "true" : "false",
              s.value("touchdown_events", 0), static_cast<long long>(s["samples"].value("logged", 0)),
              static_cast<long long>(s["samples"].value("expected", 0)),
              static_cast<long long>(s["samples"].value("gaps", 0)));
  if (s.contains("delay")) {
    std::printf("loop delay: configured %.4g ms (%d samples), measured p50 %.4g ms p99 %.4g ms\n",
                1e3 * s["delay"].value("configured_s", 0.0), s["delay"].value("loop_steps", 0),
                1e3 * s["delay"].value("measured_p50_s", 0.0), 1e3 * s["delay"].value("measured_p99_s", 0.0));
  }
  std::printf("%-16s %-6s %10s %10s %10s %10s %10s\n", "window", "chan",
              (std::string("0-pk ") + unit).c_str(), (std::string("pk-pk ") + unit).c_str(),
              (std::string("1X ") + unit).c_str(), "ctl pk-pk V", "ctl 1X V");
  if (s.contains("windows")) {
    for (const auto& w : s["windows"]) {
      for (auto it = w["channels"].begin(); it != w["channels"].end(); ++it) {
        const auto& c = it.value();
        std::printf("%-16s %-6s %10.4g %10.4g %10.4g %10.4g %10.4g\n", w.value("label", "").c_str(),
                    it.key().c_str(), scale * c.value("vib_0pk_m", 0.0), scale * c.value("vib_pkpk_m", 0.0),
                    scale * c.value("vib_1x_m", 0.0), c.value("ctl_pkpk_V", 0.0), c.value("ctl_1x_V", 0.0));
      }
    }
  }
  if (s.contains("regulation") && s["regulation"].is_object()) {
    std::printf("regulation, before and after (table 5.1):\n%s",
                monitor::format_regulation_text(s["regulation"], s.value("displacement_unit", "m")).c_str());
  }
  std::printf("ISO 14839-2 zone %s, API 617 %s\n\n", s.value("iso14839_2_zone", "?").c_str(),
              s.value("api617_ok", false) ? "ok" : "exceeded");
}

}  // namespace amb::tools
