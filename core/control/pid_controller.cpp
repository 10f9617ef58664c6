#include "core/control/pid_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/config/toml_reader.hpp"
#include "core/util/error.hpp"

namespace amb::control {

PidGains default_rotor_pid_gains() {
  PidGains g;
  g.kp = 0.8;
  g.ki = 20.0;
  g.kd = 0.6e-3;
  g.derivative_filter_s = 50e-6;
  g.lowpass_hz = 0.0;
  return g;
}

PidController::PidController(PidGains gains, PidControllerOptions options)
    : gains_(gains), options_(std::move(options)) {}

void PidController::configure() {
  const std::string who = "controller " + options_.name + ": ";
  auto bad = [&](const std::string& field, double v, const std::string& why) {
    throw ConfigError(who + field + " = " + config::format_number(v) + ": " + why);
  };
  if (!(std::isfinite(gains_.kp) && gains_.kp > 0.0)) bad("kp", gains_.kp, "must be > 0");
  if (!(std::isfinite(gains_.ki) && gains_.ki >= 0.0)) bad("ki", gains_.ki, "must be >= 0");
  if (!(std::isfinite(gains_.kd) && gains_.kd >= 0.0)) bad("kd", gains_.kd, "must be >= 0");
  if (!(std::isfinite(gains_.derivative_filter_s) && gains_.derivative_filter_s > 0.0)) {
    bad("derivative_filter_s", gains_.derivative_filter_s, "must be > 0");
  }
  if (!(options_.sample_time_s > 0.0)) bad("sample_time_s", options_.sample_time_s, "must be > 0");
  const double nyquist_hz = 0.5 / options_.sample_time_s;
  if (!(std::isfinite(gains_.lowpass_hz) && gains_.lowpass_hz >= 0.0 && gains_.lowpass_hz < nyquist_hz)) {
    bad("lowpass_hz", gains_.lowpass_hz,
        "must be in [0, Nyquist = " + config::format_number(nyquist_hz) + ")");
  }
  if (options_.channels < 1 || options_.channels > static_cast<int>(kMaxChannels)) {
    bad("channels", options_.channels, "must be in [1, 8]");
  }
  if (!(options_.command_limit_V > 0.0)) bad("command_limit_V", options_.command_limit_V, "must be > 0");
  if (!(options_.sensor_limit_V > 0.0)) bad("sensor_limit_V", options_.sensor_limit_V, "must be > 0");
  if (gains_.lowpass_hz > 0.0) {
    // Butterworth biquad (Q = 1/sqrt 2) by the bilinear transform, prewarped to the corner frequency.
    const double k = std::tan(std::numbers::pi * gains_.lowpass_hz * options_.sample_time_s);
    const double q = 1.0 / std::numbers::sqrt2;
    const double norm = 1.0 / (1.0 + k / q + k * k);
    b0_ = k * k * norm;
    b1_ = 2.0 * b0_;
    b2_ = b0_;
    a1_ = 2.0 * (k * k - 1.0) * norm;
    a2_ = (1.0 - k / q + k * k) * norm;
  } else {
    b0_ = 1.0;
    b1_ = b2_ = a1_ = a2_ = 0.0;
  }
}

void PidController::activate() {
  ch_.fill(Channel{});
  active_ = true;
}

void PidController::update(const ControllerInput& in, ControllerOutput& out) noexcept {
  const auto n = static_cast<std::size_t>(options_.channels);
  out.command_V.size = n;
  out.saturated = false;
  out.input_rejected = false;
  if (!active_) {
    for (std::size_t i = 0; i < n; ++i) out.command_V[i] = 0.0;
    return;
  }
  const double ts = options_.sample_time_s;
  const double tau = gains_.derivative_filter_s;
  const double lim = options_.command_limit_V;
  for (std::size_t i = 0; i < n; ++i) {
    Channel& c = ch_[i];
    double y = i < in.sensor_V.size ? in.sensor_V[i] : kNoValue;
    if (std::isfinite(y) && std::abs(y) <= options_.sensor_limit_V) {
      c.last_good_y = y;
    } else {
      y = c.last_good_y;
      out.input_rejected = true;
    }
    c.derivative = (tau * c.derivative + (y - c.previous_y)) / (tau + ts);
    c.previous_y = y;
    const double pd = gains_.kp * y + gains_.kd * c.derivative;
    const double increment = gains_.ki * ts * y;
    double v = -(pd + c.integral + increment);
    double filtered = b0_ * v + c.lp_z1;
    // Conditional integration: do not integrate further into a limit the output already sits at.
    if ((filtered > lim && -increment > 0.0) || (filtered < -lim && -increment < 0.0)) {
      v = -(pd + c.integral);
      filtered = b0_ * v + c.lp_z1;
    } else {
      c.integral += increment;
    }
    c.lp_z1 = b1_ * v - a1_ * filtered + c.lp_z2;
    c.lp_z2 = b2_ * v - a2_ * filtered;
    if (!std::isfinite(filtered)) {
      filtered = 0.0;
      out.saturated = true;
    }
    if (filtered > lim || filtered < -lim) {
      filtered = std::clamp(filtered, -lim, lim);
      out.saturated = true;
    }
    out.command_V[i] = filtered;
  }
}

void PidController::deactivate() noexcept {
  active_ = false;
  ch_.fill(Channel{});
}

numerics::StateSpace PidController::to_state_space() const {
  // Per channel, states (I[k-1], D[k-1], y[k-1]); see the header for the recursion.
  const double ts = options_.sample_time_s;
  const double tau = gains_.derivative_filter_s;
  const double a = tau / (tau + ts);
  const double c = 1.0 / (tau + ts);
  const bool lp = gains_.lowpass_hz > 0.0;
  const int per = lp ? 5 : 3;
  const int m = options_.channels;
  numerics::StateSpace s;
  s.Ts = ts;
  s.A = Eigen::MatrixXd::Zero(per * m, per * m);
  s.B = Eigen::MatrixXd::Zero(per * m, m);
  s.C = Eigen::MatrixXd::Zero(m, per * m);
  s.D = Eigen::MatrixXd::Zero(m, m);
  for (int i = 0; i < m; ++i) {
    const int o = per * i;
    s.A(o, o) = 1.0;
    s.A(o + 1, o + 1) = a;
    s.A(o + 1, o + 2) = -c;
    s.B(o, i) = gains_.ki * ts;
    s.B(o + 1, i) = c;
    s.B(o + 2, i) = 1.0;
    // v = Cv x + Dv y  (before the low-pass)
    const Eigen::RowVector3d cv(-1.0, -gains_.kd * a, gains_.kd * c);
    const double dv = -(gains_.kp + gains_.ki * ts + gains_.kd * c);
    if (!lp) {
      s.C.block(i, o, 1, 3) = cv;
      s.D(i, i) = dv;
      continue;
    }
    // Low-pass states (z1, z2): out = z1 + b0 v; z1' = -a1 z1 + z2 + (b1 - a1 b0) v; z2' = -a2 z1 + (b2 - a2
    // b0) v.
    const int l = o + 3;
    const double g1 = b1_ - a1_ * b0_, g2 = b2_ - a2_ * b0_;
    s.A(l, l) = -a1_;
    s.A(l, l + 1) = 1.0;
    s.A(l + 1, l) = -a2_;
    s.A.block(l, o, 1, 3) += g1 * cv;
    s.A.block(l + 1, o, 1, 3) += g2 * cv;
    s.B(l, i) = g1 * dv;
    s.B(l + 1, i) = g2 * dv;
    s.C(i, l) = 1.0;
    s.C.block(i, o, 1, 3) = b0_ * cv;
    s.D(i, i) = b0_ * dv;
  }
  return s;
}

}  // namespace amb::control
