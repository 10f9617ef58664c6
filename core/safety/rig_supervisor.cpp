#include "core/safety/rig_supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/rig/speed_profile.hpp"

namespace amb::safety {

namespace {

constexpr std::uint32_t kCommandSynchronized = 8;  // amb::msg::kCommandSynchronized
// The applied command's average, the bias the fallback starts from: two first-order lags of 50 ms each
// (-21 dB at 10 Hz, the 1X of 600 rpm), so that the shore's 1X content hardly enters it.
constexpr double kBiasTimeConstant_s = 50e-3;
constexpr double kSpinDownMargin_s = 1.0;
// The descent ends this far of the way from the centre to the rest position: close above the touchdown
// bearings, so that when the amplifiers switch off the rotor settles onto them rather than being pressed
// into them by the PID's integral, and the descent's overshoot does not strike them.
constexpr double kHoverFraction = 0.9;
// At rest: over rest_s no sensor moved by more than this fraction of the clearance.
constexpr double kAtRestFraction = 0.01;
// The longest the rig waits for it to come to rest after the amplifiers are off.
constexpr double kRestLimit_s = 2.0;
// The fallback gets this long after a trip to bring the rotor back before a large displacement counts as
// "cannot hold" (it may have to lift it off its touchdown bearings first).
constexpr double kHoldGrace_s = 0.2;

control::PidGains pid_gains(const rig::FallbackGains& g) {
  control::PidGains p;
  p.kp = g.kp;
  p.ki = g.ki;
  p.kd = g.kd;
  p.derivative_filter_s = g.derivative_filter_s;
  p.lowpass_hz = g.lowpass_hz;
  p.notch_hz = g.notch_hz;
  p.notch_quality = g.notch_quality;
  return p;
}

control::PidControllerOptions pid_options(const experiment::Experiment& e) {
  control::PidControllerOptions o;
  o.name = "fallback";
  o.channels = static_cast<int>(e.rig_info.sensor_channels.size());
  o.sample_time_s = e.sample_time_s;
  o.loop_delay_steps = 1;
  o.command_limit_V = e.rig_info.command_limit_V;
  o.sensor_limit_V = e.rig_info.sensor_limit_V;
  return o;
}

int whole_steps(double s, double ts) { return std::max(1, static_cast<int>(std::llround(s / ts))); }

// The drive has stopped below this speed; a drive that brakes slower than it says gets this much longer.
constexpr double kStandstill_rad_s = 1.0;

}  // namespace

const char* to_string(RigMode m) noexcept {
  switch (m) {
    case RigMode::kShore:
      return "shore";
    case RigMode::kFallback:
      return "fallback";
    case RigMode::kHandover:
      return "handover";
    case RigMode::kLanding:
      return "landing";
  }
  return "?";
}

const char* to_string(LandingPhase p) noexcept {
  switch (p) {
    case LandingPhase::kNone:
      return "none";
    case LandingPhase::kSpinDown:
      return "spin_down";
    case LandingPhase::kDescent:
      return "descent";
    case LandingPhase::kSettle:
      return "settle";
    case LandingPhase::kAmplifiersOff:
      return "amplifiers_off";
    case LandingPhase::kLanded:
      return "landed";
  }
  return "?";
}

const char* to_string(LandingReason r) noexcept {
  switch (r) {
    case LandingReason::kNone:
      return "none";
    case LandingReason::kEndOfRun:
      return "end_of_run";
    case LandingReason::kSignal:
      return "signal";
    case LandingReason::kCannotHold:
      return "cannot_hold";
    case LandingReason::kCommand:
      return "command";
    case LandingReason::kHardware:
      return "hardware";
  }
  return "?";
}

std::int64_t max_landing_steps(const experiment::Experiment& e) noexcept {
  const experiment::LandingSettings& l = e.landing;
  const double spin = e.rig_info.max_speed_rad_s / (l.spin_down_rpm_per_s * plant::kRpmToRadS);
  const double t = spin + kSpinDownMargin_s + l.descent_s + l.settle_s + l.amplifiers_off_s + l.rest_s +
                   kRestLimit_s + e.safety.takeover_s;
  return static_cast<std::int64_t>(std::ceil(t / e.sample_time_s)) + 4;
}

bool command_is_valid(const ChannelVector& v, double limit_V) noexcept {
  for (std::size_t i = 0; i < v.size; ++i)
    if (!(std::isfinite(v[i]) && std::abs(v[i]) <= limit_V)) return false;
  return true;
}

numerics::StateSpace fallback_model(const experiment::Experiment& e) {
  control::PidController pid(pid_gains(e.fallback_gains), pid_options(e));
  pid.configure();
  numerics::StateSpace s = pid.to_state_space();
  s.B *= e.fallback_gains.polarity;  // u = PID(polarity y)
  s.D *= e.fallback_gains.polarity;
  return s;
}

RigSupervisor::RigSupervisor(const experiment::Experiment& e)
    : e_(e),
      pid_(pid_gains(e.fallback_gains), pid_options(e)),
      enabled_(e.safety.fallback),
      threshold_(experiment::watchdog_threshold_steps(e)),
      fresh_steps_(e.loop_steps),
      takeover_steps_(whole_steps(e.safety.takeover_s, e.sample_time_s)),
      handover_steps_(whole_steps(e.safety.handover_s, e.sample_time_s)),
      polarity_(e.fallback_gains.polarity),
      bias_alpha_(std::min(1.0, e.sample_time_s / kBiasTimeConstant_s)),
      landing_enabled_(e.landing.enabled),
      landing_at_step_(e.landing.at_s >= 0.0 ? std::llround(e.landing.at_s / e.sample_time_s) : -1),
      descent_steps_(whole_steps(e.landing.descent_s, e.sample_time_s)),
      settle_steps_(static_cast<int>(std::llround(e.landing.settle_s / e.sample_time_s))),
      off_steps_(whole_steps(e.landing.amplifiers_off_s, e.sample_time_s)),
      rest_steps_(static_cast<int>(std::llround(e.landing.rest_s / e.sample_time_s))),
      spin_down_limit_steps_(static_cast<int>(std::min<std::int64_t>(
          max_landing_steps(e), std::numeric_limits<int>::max()))),
      hold_grace_steps_(whole_steps(kHoldGrace_s, e.sample_time_s)),
      spin_down_rate_rad_s2_(e.landing.spin_down_rpm_per_s * plant::kRpmToRadS),
      off_ramp_s_(e.landing.amplifiers_off_s),
      hold_limit_V_(e.landing.hold_fraction * e.rig_info.clearance_m * e.rig_info.sensor_gain_V_per_unit),
      clearance_V_(e.rig_info.clearance_m * e.rig_info.sensor_gain_V_per_unit),
      rest_limit_steps_(whole_steps(kRestLimit_s, e.sample_time_s)) {
  if (enabled_ || landing_enabled_) {
    pid_.configure();
    pid_.activate();
  }
  const std::size_t n = e.rig_info.command_channels.size();
  out_.size = from_V_.size = bias_V_.size = bias_lag_V_.size = fallback_next_.size = off_from_V_.size = n;
  in_.sensor_V.size = e.rig_info.sensor_channels.size();
  rest_V_.size = rest_from_V_.size = in_.sensor_V.size;
  for (std::size_t i = 0; i < rest_V_.size && i < e.landing.rest_V.size(); ++i) rest_V_[i] = e.landing.rest_V[i];
}

void RigSupervisor::request_landing(LandingReason why) noexcept {
  if (!landing_enabled_ || mode_ == RigMode::kLanding || requested_ != LandingReason::kNone) return;
  requested_ = why;
}

void RigSupervisor::enter_landing(std::int64_t k) noexcept {
  // As after a trip: the PID takes over bumplessly, ramped from the last applied command.
  if (mode_ == RigMode::kShore) {
    pid_.start_from(bias_V_);
    fallback_next_ = bias_V_;
  }
  from_V_ = out_;
  ramp_ = 0;
  mode_ = RigMode::kLanding;
  reason_ = requested_;
  landing_start_ = k;
  next_phase(LandingPhase::kSpinDown, k);
}

void RigSupervisor::next_phase(LandingPhase p, std::int64_t k) noexcept {
  phase_ = p;
  phase_start_ = k;
  act_pending_ = true;
  if (p == LandingPhase::kAmplifiersOff) off_from_V_ = fallback_next_;
}

void RigSupervisor::act_on(plant::PlantBackend& plant) noexcept {
  if (!act_pending_) return;
  act_pending_ = false;
  if (phase_ == LandingPhase::kSpinDown) plant.spin_down(spin_down_rate_rad_s2_);
  if (phase_ == LandingPhase::kAmplifiersOff) plant.amplifiers_off(off_ramp_s_);
}

void RigSupervisor::landing_step(std::int64_t k, const plant::Measurement& m, double ref) noexcept {
  const std::int64_t in_phase = k - phase_start_;
  // The PID's reference: the centre (the experiment's reference) until the descent, then a ramp to rest.
  double s = 0.0;
  if (phase_ == LandingPhase::kDescent)
    s = kHoverFraction * std::min(1.0, static_cast<double>(in_phase) / descent_steps_);
  if (phase_ > LandingPhase::kDescent) s = kHoverFraction;
  for (std::size_t i = 0; i < in_.sensor_V.size; ++i)
    in_.sensor_V[i] = i < m.sensor_V.size ? polarity_ * (m.sensor_V[i] - ((1.0 - s) * ref + s * rest_V_[i]))
                                          : kNoValue;
  switch (phase_) {
    case LandingPhase::kNone:
    case LandingPhase::kSpinDown:
    case LandingPhase::kDescent:
    case LandingPhase::kSettle:
      fallback_step();
      break;
    case LandingPhase::kAmplifiersOff: {
      // The command ramps to zero as the amplifiers switch off; the PID no longer acts.
      const double b = std::max(0.0, 1.0 - static_cast<double>(in_phase) / off_steps_);
      for (std::size_t i = 0; i < out_.size; ++i) out_[i] = b * off_from_V_[i];
      break;
    }
    case LandingPhase::kLanded:
      for (std::size_t i = 0; i < out_.size; ++i) out_[i] = 0.0;
      break;
  }
  switch (phase_) {
    case LandingPhase::kSpinDown:
      if (std::abs(m.speed_rad_s) < kStandstill_rad_s || in_phase >= spin_down_limit_steps_)
        next_phase(LandingPhase::kDescent, k + 1);
      break;
    case LandingPhase::kDescent:
      if (in_phase + 1 >= descent_steps_) next_phase(LandingPhase::kSettle, k + 1);
      break;
    case LandingPhase::kSettle:
      if (in_phase + 1 >= settle_steps_) next_phase(LandingPhase::kAmplifiersOff, k + 1);
      break;
    case LandingPhase::kAmplifiersOff: {
      // Landed once it has come to rest: over each rest_s after the ramp, no sensor moved by more than
      // kAtRestFraction of the clearance (or after kRestLimit_s).
      const std::int64_t after = in_phase + 1 - off_steps_;
      if (after < 0) break;
      bool still = true;
      for (std::size_t i = 0; i < m.sensor_V.size; ++i) {
        if (after == 0) rest_from_V_[i] = m.sensor_V[i];
        still = still && std::abs(m.sensor_V[i] - rest_from_V_[i]) <= kAtRestFraction * clearance_V_;
      }
      if (after > 0 && after % std::max(1, rest_steps_) == 0) {
        if (still || after >= rest_limit_steps_) {
          next_phase(LandingPhase::kLanded, k + 1);
        } else {
          for (std::size_t i = 0; i < m.sensor_V.size; ++i) rest_from_V_[i] = m.sensor_V[i];
        }
      }
      break;
    }
    default:
      break;
  }
}

void RigSupervisor::enter_fallback(bool start_pid) noexcept {
  ++counters_.watchdog_trips;
  fallback_since_ = in_.step;
  from_V_ = out_;  // the last command applied
  if (start_pid) {
    pid_.start_from(bias_V_);
    fallback_next_ = bias_V_;
  }
  ramp_ = 0;
  mode_ = RigMode::kFallback;
}

void RigSupervisor::fallback_step() noexcept {
  // The coils get the takeover ramp from the last command applied to the PID's; the PID computes the next.
  ++ramp_;
  const double a = std::min(1.0, static_cast<double>(ramp_) / takeover_steps_);
  for (std::size_t i = 0; i < out_.size; ++i) out_[i] = (1.0 - a) * from_V_[i] + a * fallback_next_[i];
  pid_.update(in_, pid_out_);
  fallback_next_ = pid_out_.command_V;
}

void RigSupervisor::step_modes(bool over, bool fresh, bool synchronized, const link::RigCommand& shore) noexcept {
  switch (mode_) {
    case RigMode::kShore:
      pid_.track(in_);
      if (over) {
        // Trip: the held command acts over this interval; the fallback's first command acts from k+1.
        enter_fallback(true);
      } else {
        out_ = shore.command_V;
      }
      break;
    case RigMode::kFallback: {
      fallback_step();
      if (!over && fresh && synchronized) {
        mode_ = RigMode::kHandover;
        ramp_ = 0;
      }
      break;
    }
    case RigMode::kHandover: {
      if (over) {
        enter_fallback(false);  // the PID is in the loop already: ramp to it from the blend
        fallback_step();
        break;
      }
      ++ramp_;
      const double b = std::min(1.0, static_cast<double>(ramp_) / handover_steps_);
      for (std::size_t i = 0; i < out_.size; ++i)
        out_[i] = (1.0 - b) * fallback_next_[i] + b * shore.command_V[i];
      pid_.update(in_, pid_out_);
      fallback_next_ = pid_out_.command_V;
      if (ramp_ >= handover_steps_) {
        ++counters_.handovers;
        mode_ = RigMode::kShore;
      }
      break;
    }
    case RigMode::kLanding:
      break;
  }
}

const ChannelVector& RigSupervisor::step(std::int64_t k, const plant::Measurement& m,
                                         const link::RigCommand& shore, std::int64_t newest_from,
                                         int newest_forecast_steps) noexcept {
  age_ = k - newest_from;  // newest_from = -1 before any command: k + 1
  // A step whose command was designed for it: applied at its apply_step, not a forecast entry or held.
  off_design_ = shore.apply_step == k && shore.forecast_index == 0 ? 0 : off_design_ + 1;
  const bool over = age_ > threshold_ + experiment::watchdog_cover_steps(newest_forecast_steps, off_design_,
                                                                          threshold_, fresh_steps_);
  const bool fresh = age_ <= fresh_steps_;
  const bool synchronized = (shore.flags & kCommandSynchronized) != 0;
  // The fallback's input: the reading against the reference, in the sense its gains were designed for.
  const double ref = experiment::reference_V(e_, k);
  in_.step = k;
  for (std::size_t i = 0; i < in_.sensor_V.size; ++i)
    in_.sensor_V[i] = i < m.sensor_V.size ? polarity_ * (m.sensor_V[i] - ref) : kNoValue;

  if (k == landing_at_step_) request_landing(LandingReason::kCommand);
  if (requested_ != LandingReason::kNone && mode_ != RigMode::kLanding) enter_landing(k);
  if (mode_ == RigMode::kLanding) {
    landing_step(k, m, ref);
    ++counters_.landing_steps;
    return out_;
  }
  if (!enabled_) {
    // The bare loop: the shore's command acts whatever the watchdog says; the PID only tracks it, for
    // a landing.
    if (over && !tripped_) ++counters_.watchdog_trips;
    if (landing_enabled_) pid_.track(in_);
    out_ = shore.command_V;
  } else {
    step_modes(over, fresh, synchronized, shore);
  }
  tripped_ = over;
  if (mode_ != RigMode::kShore) ++counters_.fallback_steps;
  // A fallback that cannot hold the rotor (past its grace after the trip) lands it.
  if (mode_ == RigMode::kFallback && landing_enabled_ && k - fallback_since_ >= hold_grace_steps_) {
    for (std::size_t i = 0; i < m.sensor_V.size; ++i) {
      if (!(std::abs(m.sensor_V[i] - ref) <= hold_limit_V_)) {
        request_landing(LandingReason::kCannotHold);
        break;
      }
    }
  }
  for (std::size_t i = 0; i < out_.size; ++i) {
    bias_lag_V_[i] += bias_alpha_ * (out_[i] - bias_lag_V_[i]);
    bias_V_[i] += bias_alpha_ * (bias_lag_V_[i] - bias_V_[i]);
  }
  return out_;
}

}  // namespace amb::safety
