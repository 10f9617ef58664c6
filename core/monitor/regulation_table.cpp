#include "core/monitor/regulation_table.hpp"

#include <array>
#include <cstdio>

namespace amb::monitor {
namespace {

using nlohmann::json;

struct Quantity {
  const char* key;
  const char* title;  // the rotor's unit; the beam's in beam_title
  const char* beam_title;
  double scale;  // shown in the title's unit
};
constexpr std::array<Quantity, 5> kQuantities = {{{"vib_pkpk_m", "vib pk-pk (um)", "tilt pk-pk (urad)", 1e6},
                                                  {"vib_1x_m", "vib 1X (um)", "tilt 1X (urad)", 1e6},
                                                  {"ctl_pkpk_V", "ctl pk-pk (V)", "ctl pk-pk (V)", 1.0},
                                                  {"ctl_1x_V", "ctl 1X (V)", "ctl 1X (V)", 1.0},
                                                  {"force_1x_N", "force 1X (N)", "torque 1X (N m)", 1.0}}};

const char* title(const Quantity& q, const std::string& unit) {
  return unit == "rad" ? q.beam_title : q.title;
}

const json* find_window(const json& windows, const char* label) {
  if (!windows.is_array()) return nullptr;
  for (const json& w : windows) {
    if (w.value("label", "") == label) return &w;
  }
  return nullptr;
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::string ratio(const json& r) { return r.is_number() ? number(100.0 * r.get<double>()) + " %" : "-"; }

}  // namespace

json regulation_comparison(const json& windows) {
  const json* off = find_window(windows, kRegulatorOffWindow);
  const json* on = find_window(windows, kRegulatorOnWindow);
  if (off == nullptr || on == nullptr || !off->contains("channels") || !on->contains("channels"))
    return nullptr;
  json channels = json::object();
  for (auto it = (*off)["channels"].begin(); it != (*off)["channels"].end(); ++it) {
    if (!(*on)["channels"].contains(it.key())) continue;
    const json& a = it.value();
    const json& b = (*on)["channels"][it.key()];
    json c = json::object();
    for (const Quantity& q : kQuantities) {
      const double x0 = a.value(q.key, 0.0), x1 = b.value(q.key, 0.0);
      c[std::string(q.key) + "_off"] = x0;
      c[std::string(q.key) + "_on"] = x1;
      c[std::string(q.key) + "_ratio"] = x0 != 0.0 ? json(x1 / x0) : json(nullptr);
    }
    channels[it.key()] = c;
  }
  return {{"off_window", kRegulatorOffWindow}, {"on_window", kRegulatorOnWindow}, {"channels", channels}};
}

std::string format_regulation_markdown(const json& reg, const std::string& unit) {
  if (!reg.is_object()) return "";
  std::string s = "| channel | quantity | " + std::string(kRegulatorOffWindow) + " | " + kRegulatorOnWindow +
                  " | on / off |\n|---|---|---|---|---|\n";
  for (auto it = reg["channels"].begin(); it != reg["channels"].end(); ++it) {
    for (const Quantity& q : kQuantities) {
      const std::string k = q.key;
      s += "| " + it.key() + " | " + title(q, unit) + " | " +
           number(q.scale * it.value()[k + "_off"].get<double>()) + " | " +
           number(q.scale * it.value()[k + "_on"].get<double>()) + " | " + ratio(it.value()[k + "_ratio"]) +
           " |\n";
    }
  }
  return s;
}

std::string format_regulation_text(const json& reg, const std::string& unit) {
  if (!reg.is_object()) return "";
  char line[256];
  std::snprintf(line, sizeof line, "%-6s %-17s %12s %12s %9s\n", "chan", "quantity", kRegulatorOffWindow,
                kRegulatorOnWindow, "on/off");
  std::string s = line;
  for (auto it = reg["channels"].begin(); it != reg["channels"].end(); ++it) {
    for (const Quantity& q : kQuantities) {
      const std::string k = q.key;
      std::snprintf(line, sizeof line, "%-6s %-17s %12.4g %12.4g %9s\n", it.key().c_str(), title(q, unit),
                    q.scale * it.value()[k + "_off"].get<double>(),
                    q.scale * it.value()[k + "_on"].get<double>(), ratio(it.value()[k + "_ratio"]).c_str());
      s += line;
    }
  }
  return s;
}

}  // namespace amb::monitor
