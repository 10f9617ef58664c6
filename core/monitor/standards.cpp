// Vibration standards (definitions in standards.hpp).
#include "core/monitor/standards.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace amb::monitor {

const char* zone_name(Zone z) {
  switch (z) {
    case Zone::kA:
      return "A";
    case Zone::kB:
      return "B";
    case Zone::kC:
      return "C";
    case Zone::kD:
      return "D";
  }
  return "?";
}

namespace {
/// ISO 14839-2 zone of displacement / Cmin; NaN counts as D.
Zone zone_of_clearance_ratio(double ratio) noexcept {
  if (!(ratio < 0.5)) return Zone::kD;
  if (ratio >= 0.4) return Zone::kC;
  if (ratio >= 0.3) return Zone::kB;
  return Zone::kA;
}
}  // namespace

Zone iso14839_2_zone(double displacement, double cmin) {
  if (!(cmin > 0.0)) throw std::invalid_argument("iso14839_2_zone: Cmin must be > 0");
  return zone_of_clearance_ratio(std::abs(displacement) / cmin);
}

Zone iso14839_3_zone(double sensitivity_peak_db) {
  if (!(sensitivity_peak_db < 14.0)) return Zone::kD;
  if (sensitivity_peak_db >= 12.0) return Zone::kC;
  if (sensitivity_peak_db >= 9.5) return Zone::kB;
  return Zone::kA;
}

double api617_limit_m(double speed_rpm) {
  constexpr double kCap_um = 25.4;
  const double n = std::abs(speed_rpm);
  if (!(n > 1.0)) return kCap_um * 1e-6;
  return std::min(kCap_um, kCap_um * std::sqrt(12000.0 / n)) * 1e-6;
}

StandardsMonitor::StandardsMonitor(std::vector<std::string> channel_names, double clearance_m,
                                   const std::string& displacement_unit, double sample_rate_hz,
                                   double block_s)
    : names_(std::move(channel_names)),
      planes_(bearing_planes(names_)),
      cmin_(clearance_m),
      metres_(displacement_unit == "m") {
  if (!(sample_rate_hz > 0.0)) throw std::invalid_argument("StandardsMonitor: sample_rate_hz must be > 0");
  if (!(block_s > 0.0)) throw std::invalid_argument("StandardsMonitor: block_s must be > 0");
  block_samples_ = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(block_s * sample_rate_hz)));
  block_min_.assign(names_.size(), 0.0);
  block_max_.assign(names_.size(), 0.0);
}

void StandardsMonitor::push(const EventRecord& e) noexcept {
  if (event_count_ < events_.size()) events_[event_count_++] = e;
}

void StandardsMonitor::end_block(double time_s, std::uint64_t step) noexcept {
  char text[kEventTextSize];
  if (block_zone_ < zone_) {
    zone_ = block_zone_;
    std::snprintf(text, sizeof text, "back to zone %s", zone_name(zone_));
    push(make_event(time_s, step, "iso14839_2_zone", static_cast<double>(zone_), text));
  }
  if (api_bad_ && !block_api_bad_) {
    api_bad_ = false;
    push(make_event(time_s, step, "api617_ok", 0.0, "pk-pk within the API 617 limit for a whole block"));
  }
  if (vib_bad_ && !block_vib_bad_) {
    vib_bad_ = false;
    push(make_event(time_s, step, "vib_0pk_ok", 0.0, "0-pk below 0.075 mm for a whole block"));
  }
  in_block_ = 0;
  block_zone_ = Zone::kA;
  block_api_bad_ = false;
  block_vib_bad_ = false;
  block_speed_max_rpm_ = 0.0;
}

std::span<const EventRecord> StandardsMonitor::update(double time_s, std::uint64_t step, const double* x,
                                                      double speed_rad_s) noexcept {
  event_count_ = 0;
  if (in_block_ == block_samples_) end_block(time_s, step);
  char text[kEventTextSize];
  const std::size_t n = names_.size();
  if (in_block_ == 0) {
    for (std::size_t k = 0; k < n; ++k) block_min_[k] = block_max_[k] = x[k];
  }
  ++in_block_;
  if (std::isfinite(speed_rad_s)) {
    block_speed_max_rpm_ = std::max(block_speed_max_rpm_, std::abs(speed_rad_s) * kRadPerSecondToRpm);
  }

  // ISO 14839-2 from the radius of each plane.
  if (cmin_ > 0.0) {
    for (const BearingPlane& p : planes_) {
      const double r = p.y >= 0 ? std::hypot(x[p.x], x[p.y]) : std::abs(x[p.x]);
      const Zone z = zone_of_clearance_ratio(r / cmin_);
      block_zone_ = std::max(block_zone_, z);
      if (z > zone_) {
        zone_ = z;
        worst_zone_ = std::max(worst_zone_, z);
        std::snprintf(text, sizeof text, "%s radius %.4g (%.3g Cmin): zone %s", p.name.c_str(), r, r / cmin_,
                      zone_name(z));
        push(make_event(time_s, step, "iso14839_2_zone", r, text));
      }
    }
  }

  if (metres_) {
    const double limit = api617_limit_m(block_speed_max_rpm_);
    for (std::size_t k = 0; k < n; ++k) {
      const double v = x[k];
      block_min_[k] = std::min(block_min_[k], v);
      block_max_[k] = std::max(block_max_[k], v);
      const double pkpk = block_max_[k] - block_min_[k];
      if (!(pkpk <= limit)) {
        block_api_bad_ = true;
        if (!api_bad_) {
          api_bad_ = api_ever_ = true;
          std::snprintf(text, sizeof text, "%s pk-pk %.4g um > API 617 limit %.4g um at %.0f rpm",
                        names_[k].c_str(), pkpk * 1e6, limit * 1e6, block_speed_max_rpm_);
          push(make_event(time_s, step, "api617_exceeded", pkpk, text));
        }
      }
      if (!(std::abs(v) <= kVibrationLimit0pk_m)) {
        block_vib_bad_ = true;
        if (!vib_bad_) {
          vib_bad_ = vib_ever_ = true;
          std::snprintf(text, sizeof text, "%s |x| %.4g um > 75 um (0-pk limit)", names_[k].c_str(),
                        std::abs(v) * 1e6);
          push(make_event(time_s, step, "vib_0pk_exceeded", std::abs(v), text));
        }
      }
    }
  }
  return {events_.data(), event_count_};
}

}  // namespace amb::monitor
