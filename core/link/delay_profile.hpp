#pragma once
// Deterministic one-way delay of a link direction: the nominal delay of the cable and equipment, and the
// time-varying delay D(t) on top of it.
//
// Nominal delay = propagation + equipment_latency_s + serialization, with
//   propagation   = cable_length_km * 1000 / (velocity_factor * c)   (or delay_s given directly)
//   serialization = frame_bytes * 8 / bit_rate_bps                    (0 when both are 0)
//
// Time-varying delay, eq. (4.1)-(4.2) of the dissertation: the receiver at time t gets what was sent at
// phi(t) = t - D(t). The assumptions 0 <= D(t) <= Dbar and dphi/dt > 0 (dD/dt < 1) are enforced when the
// profile is built: on every segment of a piecewise-linear profile (step, ramp, csv) and analytically for a
// sine (amplitude * 2 pi f < 1). D is a function of the RECEIVE time, as in (4.2). A message sent at s
// is therefore released at r = phi^-1(s) (unique because phi is strictly increasing), and its delay is
// r - s; delay_for_send_time() computes that. With phi increasing, the deterministic part alone never
// reorders messages.
//
// A downward step of the delay makes phi jump forward: messages sent during the jump are all released
// at the instant of the step (r = inf{t : phi(t) >= s}). An upward step cannot satisfy dD/dt < 1 and
// needs transition_s > size_s.
#include <string>
#include <vector>

#include "core/link/link_config.hpp"

namespace amb::link {

/// Propagation delay of the cable (or delay_s), without equipment and serialization.
double propagation_delay_s(const DirectionConfig& config);
/// frame_bytes * 8 / bit_rate_bps, 0 when off.
double serialization_delay_s(const DirectionConfig& config);
/// propagation + equipment + serialization: the delay without profile and jitter.
double nominal_delay_s(const DirectionConfig& config);

/// A delay in whole samples for lockstep: steps = round(delay_s / Ts) (half away from zero), and the part
/// that rounding leaves out, remainder_s = delay_s - steps * Ts (in [-Ts/2, Ts/2]).
struct LockstepDelay {
  long long steps = 0;
  double remainder_s = 0.0;
};
/// Requires sample_time_s > 0 and delay_s >= 0 (asserted).
LockstepDelay lockstep_delay(double delay_s, double sample_time_s);

/// D(t) of one direction (nominal + profile). Immutable; every method is REAL-TIME SAFE (no allocation,
/// no exception, bounded time).
class DelayProfile {
 public:
  /// Builds and checks the profile of `config`. `path` prefixes keys in messages ("link.uplink").
  /// Throws amb::ConfigError if D(t) < 0 somewhere or dD/dt >= 1 on some segment.
  DelayProfile(const DirectionConfig& config, const std::string& path);

  /// D(t) in s: total deterministic delay of what is received at time t (right-continuous at jumps).
  double delay_at(double t_s) const noexcept;
  /// phi(t) = t - D(t), eq. (4.2): the send time of what is received at t.
  double phi(double t_s) const noexcept { return t_s - delay_at(t_s); }
  /// The delay of a message sent at `send_s`: r - send_s where r = phi^-1(send_s).
  double delay_for_send_time(double send_s) const noexcept;

  double nominal_delay_s() const noexcept { return nominal_s_; }
  /// Bounds of D(t) over all t (Dbar = max_delay_s()).
  double min_delay_s() const noexcept { return min_s_; }
  double max_delay_s() const noexcept { return max_s_; }
  bool is_constant() const noexcept { return shape_ == Shape::kConstant; }

 private:
  enum class Shape { kConstant, kPiecewise, kSine };

  void build_piecewise(std::vector<ProfilePoint> points, const DirectionConfig& config,
                       const std::string& path);
  double piecewise_delay(double t_s) const noexcept;
  double piecewise_delay_for_send(double send_s) const noexcept;
  double sine_delay_for_send(double send_s) const noexcept;

  Shape shape_ = Shape::kConstant;
  double nominal_s_ = 0.0;
  double min_s_ = 0.0;
  double max_s_ = 0.0;
  // Piecewise: breakpoints of the total delay, and phi at each breakpoint (non-decreasing).
  std::vector<double> time_s_;
  std::vector<double> total_s_;
  std::vector<double> phi_s_;
  // Sine: D = nominal + offset + amplitude * sin(omega t + phase).
  double offset_s_ = 0.0;
  double amplitude_s_ = 0.0;
  double omega_rad_s_ = 0.0;
  double phase_rad_ = 0.0;
};

}  // namespace amb::link
