#include "core/safety/rig_supervisor.hpp"

#include <algorithm>
#include <cmath>

namespace amb::safety {

namespace {

constexpr std::uint32_t kCommandSynchronized = 8;  // amb::msg::kCommandSynchronized
// The applied command's average, the bias the fallback starts from: two first-order lags of 50 ms each
// (-21 dB at 10 Hz, the 1X of 600 rpm), so that the shore's 1X content hardly enters it.
constexpr double kBiasTimeConstant_s = 50e-3;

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

}  // namespace

const char* to_string(RigMode m) noexcept {
  switch (m) {
    case RigMode::kShore:
      return "shore";
    case RigMode::kFallback:
      return "fallback";
    case RigMode::kHandover:
      return "handover";
  }
  return "?";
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
      bias_alpha_(std::min(1.0, e.sample_time_s / kBiasTimeConstant_s)) {
  if (enabled_) {
    pid_.configure();
    pid_.activate();
  }
  const std::size_t n = e.rig_info.command_channels.size();
  out_.size = from_V_.size = bias_V_.size = bias_lag_V_.size = fallback_next_.size = n;
  in_.sensor_V.size = e.rig_info.sensor_channels.size();
}

void RigSupervisor::enter_fallback(bool start_pid) noexcept {
  ++counters_.watchdog_trips;
  from_V_ = out_;  // the last command applied
  if (start_pid) {
    pid_.start_from(bias_V_);
    fallback_next_ = bias_V_;
  }
  ramp_ = 0;
  mode_ = RigMode::kFallback;
}

const ChannelVector& RigSupervisor::step(std::int64_t k, const plant::Measurement& m,
                                         const link::RigCommand& shore, std::int64_t newest_from) noexcept {
  age_ = k - newest_from;  // newest_from = -1 before any command: k + 1
  const bool over = age_ > threshold_;
  const bool fresh = age_ <= fresh_steps_;
  const bool synchronized = (shore.flags & kCommandSynchronized) != 0;
  // The fallback's input: the reading against the reference, in the sense its gains were designed for.
  const double ref = experiment::reference_V(e_, k);
  in_.step = k;
  for (std::size_t i = 0; i < in_.sensor_V.size; ++i)
    in_.sensor_V[i] = i < m.sensor_V.size ? polarity_ * (m.sensor_V[i] - ref) : kNoValue;

  if (!enabled_) {
    if (over && !tripped_) ++counters_.watchdog_trips;
    tripped_ = over;
    out_ = shore.command_V;
    return out_;
  }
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
      ++ramp_;
      const double a = std::min(1.0, static_cast<double>(ramp_) / takeover_steps_);
      for (std::size_t i = 0; i < out_.size; ++i) out_[i] = (1.0 - a) * from_V_[i] + a * fallback_next_[i];
      pid_.update(in_, pid_out_);
      fallback_next_ = pid_out_.command_V;
      if (!over && fresh && synchronized) {
        mode_ = RigMode::kHandover;
        ramp_ = 0;
      }
      break;
    }
    case RigMode::kHandover: {
      if (over) {
        enter_fallback(false);  // the PID is in the loop already: ramp to it from the blend
        ++ramp_;
        const double a = std::min(1.0, static_cast<double>(ramp_) / takeover_steps_);
        for (std::size_t i = 0; i < out_.size; ++i) out_[i] = (1.0 - a) * from_V_[i] + a * fallback_next_[i];
        pid_.update(in_, pid_out_);
        fallback_next_ = pid_out_.command_V;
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
  }
  tripped_ = over;
  if (mode_ != RigMode::kShore) ++counters_.fallback_steps;
  for (std::size_t i = 0; i < out_.size; ++i) {
    bias_lag_V_[i] += bias_alpha_ * (out_[i] - bias_lag_V_[i]);
    bias_V_[i] += bias_alpha_ * (bias_lag_V_[i] - bias_V_[i]);
  }
  return out_;
}

}  // namespace amb::safety
