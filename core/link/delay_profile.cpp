#include "core/link/delay_profile.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/config/toml_reader.hpp"
#include "core/util/error.hpp"

namespace amb::link {

using config::format_number;

double propagation_delay_s(const DirectionConfig& config) {
  switch (config.propagation) {
    case PropagationForm::kCable:
      return config.cable_length_km * 1000.0 / (config.velocity_factor * kSpeedOfLight_m_s);
    case PropagationForm::kDelay:
      return config.delay_s;
    case PropagationForm::kNone:
      break;
  }
  return 0.0;
}

double serialization_delay_s(const DirectionConfig& config) {
  if (config.frame_bytes == 0 || config.bit_rate_bps == 0.0) return 0.0;
  return static_cast<double>(config.frame_bytes) * 8.0 / config.bit_rate_bps;
}

double nominal_delay_s(const DirectionConfig& config) {
  return propagation_delay_s(config) + config.equipment_latency_s + serialization_delay_s(config);
}

LockstepDelay lockstep_delay(double delay_s, double sample_time_s) {
  assert(sample_time_s > 0.0 && delay_s >= 0.0);
  LockstepDelay d;
  d.steps = std::llround(delay_s / sample_time_s);
  d.remainder_s = delay_s - static_cast<double>(d.steps) * sample_time_s;
  return d;
}

namespace {

// Why dD/dt < 1 matters, said once for every message.
constexpr const char* kPhiReason = "so that phi(t) = t - D(t) increases (dissertation eq. 4.2)";

[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& reason) {
  throw ConfigError(key + " = " + value + ": " + reason);
}

std::string quoted(const std::string& s) { return '"' + s + '"'; }

// Computed quantities (slopes) are shown to 6 significant digits; the user's own values in full.
std::string approx(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

}  // namespace

DelayProfile::DelayProfile(const DirectionConfig& config, const std::string& path)
    : nominal_s_(link::nominal_delay_s(config)), min_s_(nominal_s_), max_s_(nominal_s_) {
  const ProfileConfig& p = config.profile;
  const std::string key = path + ".profile.";
  switch (p.kind) {
    case ProfileKind::kConstant:
      break;
    case ProfileKind::kStep: {
      if (p.size_s > 0.0 && !(p.size_s < p.transition_s)) {
        fail(key + "transition_s", format_number(p.transition_s),
             "a step up of size_s = " + format_number(p.size_s) +
                 " needs transition_s > size_s (dD/dt < 1) " + kPhiReason);
      }
      if (nominal_s_ + p.size_s < 0.0) {
        fail(key + "size_s", format_number(p.size_s),
             "the delay after the step, nominal " + format_number(nominal_s_) + " s + size_s, must be >= 0");
      }
      build_piecewise({{p.time_s, 0.0, 0}, {p.time_s + p.transition_s, p.size_s, 0}}, config, path);
      break;
    }
    case ProfileKind::kRamp: {
      const double slope = p.size_s / (p.end_s - p.start_s);
      if (!(slope < 1.0)) {
        fail(key + "size_s", format_number(p.size_s),
             "the ramp slope dD/dt = size_s / (end_s - start_s) = " + approx(slope) + " must be < 1 " +
                 kPhiReason);
      }
      if (nominal_s_ + p.size_s < 0.0) {
        fail(key + "size_s", format_number(p.size_s),
             "the delay after the ramp, nominal " + format_number(nominal_s_) + " s + size_s, must be >= 0");
      }
      build_piecewise({{p.start_s, 0.0, 0}, {p.end_s, p.size_s, 0}}, config, path);
      break;
    }
    case ProfileKind::kSine: {
      omega_rad_s_ = 2.0 * std::numbers::pi * p.frequency_hz;
      const double max_slope = p.amplitude_s * omega_rad_s_;
      if (!(max_slope < 1.0)) {
        fail(key + "amplitude_s", format_number(p.amplitude_s),
             "max dD/dt = amplitude_s * 2 pi frequency_hz = " + approx(max_slope) + " must be < 1 " +
                 kPhiReason);
      }
      if (nominal_s_ + p.offset_s - p.amplitude_s < 0.0) {
        fail(key + "offset_s", format_number(p.offset_s),
             "the smallest delay, nominal " + format_number(nominal_s_) +
                 " s + offset_s - amplitude_s, must be >= 0");
      }
      shape_ = Shape::kSine;
      offset_s_ = p.offset_s;
      amplitude_s_ = p.amplitude_s;
      phase_rad_ = p.phase_rad;
      min_s_ = nominal_s_ + offset_s_ - amplitude_s_;
      max_s_ = nominal_s_ + offset_s_ + amplitude_s_;
      break;
    }
    case ProfileKind::kCsv:
      if (p.points.empty()) fail(key + "file", quoted(p.file), "the profile has no rows");
      build_piecewise(p.points, config, path);
      break;
  }
}

void DelayProfile::build_piecewise(std::vector<ProfilePoint> points, const DirectionConfig& config,
                                   const std::string& path) {
  const std::string key = path + ".profile.file";
  const std::string file = quoted(config.profile.file);
  const auto where = [](const ProfilePoint& q) {
    return q.line > 0 ? "line " + std::to_string(q.line) + ": " : std::string();
  };
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ProfilePoint& q = points[i];
    const double total = nominal_s_ + q.delay_s;
    if (total < 0.0) {
      fail(key, file,
           where(q) + "delay_s = " + format_number(q.delay_s) + " gives D = nominal " +
               format_number(nominal_s_) + " s + delay_s = " + format_number(total) + " s, must be >= 0");
    }
    if (i == 0) continue;
    const ProfilePoint& prev = points[i - 1];
    if (q.time_s < prev.time_s) {
      fail(key, file,
           where(q) + "time_s = " + format_number(q.time_s) + " is before the previous row's " +
               format_number(prev.time_s) + ": times must not decrease");
    }
    const double rise = q.delay_s - prev.delay_s;
    const double dt = q.time_s - prev.time_s;
    // Equal times are a jump; only a downward jump keeps phi increasing.
    if (rise > 0.0 && !(rise < dt)) {
      const std::string slope = dt > 0.0 ? approx(rise / dt) : std::string("inf");
      fail(key, file,
           where(q) + "dD/dt = " + slope + " between t = " + format_number(prev.time_s) +
               " s and t = " + format_number(q.time_s) + " s must be < 1 " + kPhiReason);
    }
  }
  shape_ = Shape::kPiecewise;
  time_s_.clear();
  total_s_.clear();
  phi_s_.clear();
  for (const ProfilePoint& q : points) {
    time_s_.push_back(q.time_s);
    total_s_.push_back(nominal_s_ + q.delay_s);
    phi_s_.push_back(q.time_s - (nominal_s_ + q.delay_s));
  }
  min_s_ = *std::min_element(total_s_.begin(), total_s_.end());
  max_s_ = *std::max_element(total_s_.begin(), total_s_.end());
}

double DelayProfile::delay_at(double t_s) const noexcept {
  switch (shape_) {
    case Shape::kConstant:
      return nominal_s_;
    case Shape::kPiecewise:
      return piecewise_delay(t_s);
    case Shape::kSine:
      return nominal_s_ + offset_s_ + amplitude_s_ * std::sin(omega_rad_s_ * t_s + phase_rad_);
  }
  return nominal_s_;
}

double DelayProfile::piecewise_delay(double t_s) const noexcept {
  // i = last breakpoint with time <= t (the one after a jump when two share a time).
  const auto it = std::upper_bound(time_s_.begin(), time_s_.end(), t_s);
  if (it == time_s_.begin()) return total_s_.front();
  const std::size_t i = static_cast<std::size_t>(it - time_s_.begin()) - 1;
  if (i + 1 == time_s_.size()) return total_s_.back();
  const double m = (total_s_[i + 1] - total_s_[i]) / (time_s_[i + 1] - time_s_[i]);
  return total_s_[i] + m * (t_s - time_s_[i]);
}

double DelayProfile::delay_for_send_time(double send_s) const noexcept {
  switch (shape_) {
    case Shape::kConstant:
      return nominal_s_;
    case Shape::kPiecewise:
      return piecewise_delay_for_send(send_s);
    case Shape::kSine:
      return sine_delay_for_send(send_s);
  }
  return nominal_s_;
}

double DelayProfile::piecewise_delay_for_send(double send_s) const noexcept {
  // phi is piecewise linear with slope 1 - m > 0 on each segment and jumps up at downward steps.
  const auto it = std::upper_bound(phi_s_.begin(), phi_s_.end(), send_s);
  if (it == phi_s_.begin()) return total_s_.front();
  const std::size_t i = static_cast<std::size_t>(it - phi_s_.begin()) - 1;
  if (i + 1 == phi_s_.size()) return total_s_.back();
  const double dt = time_s_[i + 1] - time_s_[i];
  if (dt == 0.0) return time_s_[i] - send_s;  // sent during a downward jump: released at the jump
  const double m = (total_s_[i + 1] - total_s_[i]) / dt;
  const double r = time_s_[i] + (send_s - phi_s_[i]) / (1.0 - m);
  return total_s_[i] + m * (r - time_s_[i]);
}

double DelayProfile::sine_delay_for_send(double send_s) const noexcept {
  // Solve g(r) = r - D(r) - s = 0. g is strictly increasing (g' >= 1 - A omega > 0) and changes sign on
  // [s + Dmin, s + Dmax]: Newton's method, falling back to bisection whenever a step leaves the bracket.
  double lo = send_s + min_s_;
  double hi = send_s + max_s_;
  double r = send_s + delay_at(send_s);
  for (int iter = 0; iter < 60; ++iter) {
    const double g = r - delay_at(r) - send_s;
    if (g == 0.0) break;
    if (g < 0.0) {
      lo = r;
    } else {
      hi = r;
    }
    const double dg = 1.0 - amplitude_s_ * omega_rad_s_ * std::cos(omega_rad_s_ * r + phase_rad_);
    double next = r - g / dg;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - r) <= 1e-15 * std::max(1.0, std::abs(r))) {
      r = next;
      break;
    }
    r = next;
  }
  return delay_at(r);
}

}  // namespace amb::link
