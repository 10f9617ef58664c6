#include "core/rig/speed_profile.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/config/limits.hpp"

namespace amb::plant {

SpeedProfile SpeedProfile::constant(double speed_rad_s) { return piecewise({0.0}, {speed_rad_s}, "speed"); }

namespace {
/// The range of a speed key, in rpm as the keys are.
config::NumberCheck speed_range_rpm(double max_speed_rpm) {
  return config::in_range(0.0, max_speed_rpm, false, false, "the rig file's max_speed_rpm");
}
const config::NumberCheck& time_range() {
  static const config::NumberCheck check = config::in_range(0.0, config::kMaxRunDuration_s);
  return check;
}
}  // namespace

SpeedProfile SpeedProfile::piecewise(std::vector<double> time_s, std::vector<double> speed_rad_s,
                                     const std::string& what, double max_speed_rad_s) {
  if (time_s.empty() || time_s.size() != speed_rad_s.size()) {
    throw ConfigError(what + ": time_s and speed_rpm must be non-empty and of equal length (got " +
                      std::to_string(time_s.size()) + " and " + std::to_string(speed_rad_s.size()) + ")");
  }
  for (std::size_t i = 0; i < time_s.size(); ++i) {
    const std::string index = "[" + std::to_string(i) + "]";
    config::check_number(what + ".time_s" + index, time_s[i], time_range());
    if (i > 0 && time_s[i] <= time_s[i - 1]) {
      throw ConfigError(what + ".time_s" + index + " = " + config::format_number(time_s[i]) +
                        ": times must be strictly increasing");
    }
    // In rpm as the keys are; a speed read as x rpm and a bound of x rpm convert alike, so x passes.
    config::check_number(what + ".speed_rpm" + index, speed_rad_s[i] / kRpmToRadS,
                         speed_range_rpm(max_speed_rad_s / kRpmToRadS));
  }
  SpeedProfile p;
  p.t_ = std::move(time_s);
  p.w_ = std::move(speed_rad_s);
  p.angle_at_knot_.assign(p.t_.size(), 0.0);
  // Before the first knot the speed is w_[0]; the angle at t_[0] is w_[0] * t_[0].
  p.angle_at_knot_[0] = p.w_[0] * p.t_[0];
  for (std::size_t i = 1; i < p.t_.size(); ++i) {
    p.angle_at_knot_[i] = p.angle_at_knot_[i - 1] + 0.5 * (p.w_[i] + p.w_[i - 1]) * (p.t_[i] - p.t_[i - 1]);
  }
  return p;
}

double SpeedProfile::speed_rad_s(double t) const noexcept {
  if (t_.empty()) return 0.0;
  if (t <= t_.front()) return w_.front();
  if (t >= t_.back()) return w_.back();
  const auto it = std::upper_bound(t_.begin(), t_.end(), t);
  const std::size_t i = static_cast<std::size_t>(it - t_.begin());
  const double a = (t - t_[i - 1]) / (t_[i] - t_[i - 1]);
  return w_[i - 1] + a * (w_[i] - w_[i - 1]);
}

double SpeedProfile::angle_rad(double t) const noexcept {
  if (t_.empty()) return 0.0;
  if (t <= t_.front()) return w_.front() * t;
  if (t >= t_.back()) return angle_at_knot_.back() + w_.back() * (t - t_.back());
  const auto it = std::upper_bound(t_.begin(), t_.end(), t);
  const std::size_t i = static_cast<std::size_t>(it - t_.begin());
  const double wt = speed_rad_s(t);
  return angle_at_knot_[i - 1] + 0.5 * (w_[i - 1] + wt) * (t - t_[i - 1]);
}

double SpeedProfile::speed_rad_s(double t, double t0, double rate) const noexcept {
  if (!(t > t0)) return speed_rad_s(t);
  return std::max(0.0, speed_rad_s(t0) - rate * (t - t0));
}

double SpeedProfile::angle_rad(double t, double t0, double rate) const noexcept {
  if (!(t > t0)) return angle_rad(t);
  const double w0 = speed_rad_s(t0);
  // Braking at a constant rate until standstill: the angle grows as w0 dt - rate dt^2 / 2 until then.
  const double dt = rate > 0.0 ? std::min(t - t0, w0 / rate) : t - t0;
  return angle_rad(t0) + w0 * dt - 0.5 * rate * dt * dt;
}

double SpeedProfile::max_speed_rad_s() const noexcept {
  return w_.empty() ? 0.0 : *std::max_element(w_.begin(), w_.end());
}

SpeedProfile SpeedProfile::from_config(config::TableReader& r, const std::string& base_dir,
                                       double max_speed_rpm) {
  const config::NumberCheck speed = speed_range_rpm(max_speed_rpm);
  const double max_speed_rad_s = max_speed_rpm * kRpmToRadS;
  const std::string kind = r.string("kind", "constant", {"constant", "ramp", "piecewise", "file"});
  if (kind == "constant") {
    return constant(r.number("speed_rpm", 0.0, speed) * kRpmToRadS);
  }
  if (kind == "ramp") {
    const double from = r.number("from_rpm", 0.0, speed);
    const double to = r.number("to_rpm", std::nullopt, speed);
    const double t0 = r.number("t0_s", 0.0, time_range());
    const double t1 = r.number("t1_s", std::nullopt, config::in_range(0.0, config::kMaxRunDuration_s, true));
    if (t1 <= t0) r.fail("t1_s", config::format_number(t1), "must be > t0_s = " + config::format_number(t0));
    if (t0 == 0.0)
      return piecewise({0.0, t1}, {from * kRpmToRadS, to * kRpmToRadS}, r.path(), max_speed_rad_s);
    return piecewise({0.0, t0, t1}, {from * kRpmToRadS, from * kRpmToRadS, to * kRpmToRadS}, r.path(),
                     max_speed_rad_s);
  }
  if (kind == "piecewise") {
    auto t = r.number_array("time_s", std::nullopt, time_range());
    auto w = r.number_array("speed_rpm", std::nullopt, speed);
    for (double& v : w) v *= kRpmToRadS;
    return piecewise(std::move(t), std::move(w), r.path(), max_speed_rad_s);
  }
  // kind == "file"
  std::string path = r.string("path", std::nullopt);
  std::filesystem::path p(path);
  if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
  std::ifstream in(p);
  if (!in) r.fail("path", '"' + path + '"', "cannot open file " + p.string());
  std::vector<double> t, w;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    double a = 0, b = 0;
    if (!(s >> a >> b)) {
      if (t.empty() && line.find_first_of("abcdefghijklmnopqrstuvwxyz") != std::string::npos)
        continue;  // header
      throw ConfigError(p.string() + ":" + std::to_string(line_no) +
                        ": expected two numbers time_s,speed_rpm, got \"" + line + "\"");
    }
    t.push_back(a);
    w.push_back(b * kRpmToRadS);
  }
  return piecewise(std::move(t), std::move(w), p.string(), max_speed_rad_s);
}

}  // namespace amb::plant
