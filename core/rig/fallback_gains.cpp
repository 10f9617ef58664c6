#include "core/rig/fallback_gains.hpp"

#include "core/config/toml_reader.hpp"

namespace amb::rig {

FallbackGains parse_fallback_gains(const toml::table& rig_root, const std::string& label, double sample_time_s) {
  FallbackGains g;
  const toml::table* t = rig_root["fallback"].as_table();
  if (t == nullptr) return g;
  using config::in_range;
  const double nyquist_hz = 0.5 / sample_time_s;
  config::TableReader r(t, label.empty() ? "fallback" : label + ": fallback");
  g.present = true;
  g.polarity = r.number("polarity", 1.0, [](double v) {
    return v == 1.0 || v == -1.0 ? std::string() : std::string("must be 1 or -1");
  });
  g.kp = r.number("kp", std::nullopt, in_range(0.0, 1e4, true));
  g.ki = r.number("ki", 0.0, in_range(0.0, 1e5));
  g.kd = r.number("kd", 0.0, in_range(0.0, 10.0));
  g.derivative_filter_s = r.number("derivative_filter_s", std::nullopt, in_range(0.0, 1.0, true));
  g.lowpass_hz = r.number("lowpass_hz", 0.0, in_range(0.0, nyquist_hz, false, true));
  g.notch_hz = r.number("notch_hz", 0.0, in_range(0.0, nyquist_hz, false, true));
  g.notch_quality = r.number("notch_quality", 1.0, in_range(0.0, 1e3, true));
  r.finish();
  return g;
}

toml::table fallback_gains_to_toml(const FallbackGains& g) {
  return toml::table{{"polarity", g.polarity},
                     {"kp", g.kp},
                     {"ki", g.ki},
                     {"kd", g.kd},
                     {"derivative_filter_s", g.derivative_filter_s},
                     {"lowpass_hz", g.lowpass_hz},
                     {"notch_hz", g.notch_hz},
                     {"notch_quality", g.notch_quality}};
}

}  // namespace amb::rig
