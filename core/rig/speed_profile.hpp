#pragma once
// Rotor (or beam motor) speed as a function of simulated time: constant, ramp, piecewise-linear through
// points, or read from a CSV file (time_s,speed_rpm). Config keys are in rpm (speed_rpm); everything
// inside is rad/s. The profile is immutable once built, so lockstep runs are reproducible.
//
// TOML forms (table `speed`):
//   kind = "constant", speed_rpm = 6000
//   kind = "ramp", from_rpm = 0, to_rpm = 7000, t0_s = 0.5, t1_s = 4.5   (constant outside [t0, t1])
//   kind = "piecewise", time_s = [0, 1, 3], speed_rpm = [0, 600, 600]
//   kind = "file", path = "profiles/updown.csv"                          (columns time_s,speed_rpm)
// Every speed is in [0, the rig's max_speed_rpm] and every time in [0, config::kMaxRunDuration_s].
#include <limits>
#include <string>
#include <vector>

#include "core/config/toml_reader.hpp"

namespace amb::plant {

class SpeedProfile {
 public:
  /// Zero speed forever.
  SpeedProfile() = default;
  static SpeedProfile constant(double speed_rad_s);
  /// Piecewise linear through (t_i, w_i), held constant beyond the ends. Throws ConfigError (naming
  /// `what`) unless times are strictly increasing within [0, kMaxRunDuration_s] and speeds within
  /// [0, max_speed_rad_s].
  static SpeedProfile piecewise(std::vector<double> time_s, std::vector<double> speed_rad_s,
                                const std::string& what,
                                double max_speed_rad_s = std::numeric_limits<double>::max());
  /// Reads the `speed` table; `base_dir` resolves relative file paths; `max_speed_rpm` is the rig file's
  /// maximum speed, beyond which every speed key is refused.
  static SpeedProfile from_config(config::TableReader& speed, const std::string& base_dir,
                                  double max_speed_rpm);

  /// Speed at time t. Real-time safe.
  double speed_rad_s(double t) const noexcept;
  /// Rotation angle integrated from 0 to t (exact for piecewise-linear profiles). Real-time safe.
  double angle_rad(double t) const noexcept;
  double max_speed_rad_s() const noexcept;

  /// The speed and angle when the drive brakes from `spin_down_t0_s` on at `rate_rad_s2` down to
  /// standstill (the rig's landing): the profile before t0, then w(t0) - rate (t - t0), never below 0.
  /// t0 = +Inf: the profile itself. Real-time safe.
  double speed_rad_s(double t, double spin_down_t0_s, double rate_rad_s2) const noexcept;
  double angle_rad(double t, double spin_down_t0_s, double rate_rad_s2) const noexcept;

 private:
  std::vector<double> t_;
  std::vector<double> w_;
  std::vector<double> angle_at_knot_;  // cumulative integral at each knot
};

inline constexpr double kRpmToRadS = 2.0 * 3.14159265358979323846 / 60.0;

}  // namespace amb::plant
