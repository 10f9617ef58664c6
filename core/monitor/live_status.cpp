// The monitor's status line (see live_status.hpp).
#include "core/monitor/live_status.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace amb::monitor {

LiveMetrics::LiveMetrics(std::vector<std::string> channel_names, double clearance_m)
    : names_(std::move(channel_names)), planes_(bearing_planes(names_)), cmin_(clearance_m) {
  if (names_.size() > amb::kMaxChannels) names_.resize(amb::kMaxChannels);
  planes_ = bearing_planes(names_);
}

void LiveMetrics::add(double time_s, const double* x, double speed_rad_s, double link_delay_s) noexcept {
  ++samples_;
  time_s_ = time_s;
  speed_rad_s_ = speed_rad_s;
  for (std::size_t k = 0; k < names_.size(); ++k) {
    if (!std::isfinite(x[k])) nan_ = true;
    channels_[k].add(x[k]);
  }
  for (const BearingPlane& p : planes_) {
    const double r = p.y >= 0 ? std::hypot(x[p.x], x[p.y]) : std::abs(x[p.x]);
    if (std::isfinite(r)) max_radius_ = std::max(max_radius_, r);
  }
  if (std::isfinite(link_delay_s)) {
    delay_last_s_ = link_delay_s;
    delay_max_s_ = std::max(delay_max_s_, link_delay_s);
  }
}

StatusSnapshot LiveMetrics::snapshot(double elapsed_s) const noexcept {
  StatusSnapshot s;
  s.time_s = time_s_;
  s.speed_rpm = speed_rad_s_ * kRadPerSecondToRpm;
  s.channel_count = names_.size();
  for (std::size_t k = 0; k < names_.size(); ++k) {
    s.vib_0pk[k] = channels_[k].zero_to_peak();
    s.vib_pkpk[k] = channels_[k].peak_to_peak();
  }
  s.has_zone = cmin_ > 0.0;
  if (s.has_zone) s.zone = iso14839_2_zone(max_radius_, cmin_);  // cmin_ > 0: does not throw
  s.link_delay_last_s = delay_last_s_;
  s.link_delay_max_s = delay_max_s_;
  s.samples = samples_;
  s.samples_per_s = elapsed_s > 0.0 ? static_cast<double>(samples_) / elapsed_s : 0.0;
  s.nan_seen = nan_;
  return s;
}

void LiveMetrics::reset_interval() noexcept {
  for (auto& c : channels_) c.reset();
  max_radius_ = 0.0;
  delay_max_s_ = 0.0;
  samples_ = 0;
  nan_ = false;
}

std::string format_status_line(const StatusSnapshot& s, const std::vector<std::string>& names,
                               const std::string& unit) {
  const bool metres = unit == "m";
  const double scale = metres ? 1e6 : 1e3;
  char buf[96];
  std::string line;
  std::snprintf(buf, sizeof buf, "t %.1f s | %.0f rpm | 0-pk %s", s.time_s, s.speed_rpm,
                metres ? "um" : "mrad");
  line += buf;
  for (std::size_t k = 0; k < s.channel_count && k < names.size(); ++k) {
    std::snprintf(buf, sizeof buf, " %s %.1f", names[k].c_str(), s.vib_0pk[k] * scale);
    line += buf;
  }
  line += " | ISO ";
  line += s.has_zone ? zone_name(s.zone) : "-";
  std::snprintf(buf, sizeof buf, " | link %.3f ms (max %.3f) | %.0f samples/s", s.link_delay_last_s * 1e3,
                s.link_delay_max_s * 1e3, s.samples_per_s);
  line += buf;
  if (s.nan_seen) line += " | NaN!";
  return line;
}

}  // namespace amb::monitor
