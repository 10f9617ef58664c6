#include "core/control/pid_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/config/toml_reader.hpp"
#include "core/util/error.hpp"

namespace amb::control {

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
  if (!(std::isfinite(gains_.notch_hz) && gains_.notch_hz >= 0.0 && gains_.notch_hz < nyquist_hz)) {
    bad("notch_hz", gains_.notch_hz, "must be in [0, Nyquist = " + config::format_number(nyquist_hz) + ")");
  }
  if (!(std::isfinite(gains_.notch_quality) && gains_.notch_quality > 0.0)) {
    bad("notch_quality", gains_.notch_quality, "must be > 0");
  }
  const double ts = options_.sample_time_s;
  lowpass_ = gains_.lowpass_hz > 0.0 ? butterworth_lowpass_biquad(gains_.lowpass_hz, ts) : Biquad{};
  notch_ = gains_.notch_hz > 0.0 ? notch_biquad(gains_.notch_hz, gains_.notch_quality, ts) : Biquad{};
  configured_ = true;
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
    y = accept_sensor_value(y, options_.sensor_limit_V, c.last_good_y, out.input_rejected);
    c.derivative = (tau * c.derivative + (y - c.previous_y)) / (tau + ts);
    c.previous_y = y;
    const double pd = gains_.kp * y + gains_.kd * c.derivative;
    const double increment = gains_.ki * ts * y;
    // The output the filters would give for v, without advancing them.
    auto peek = [&](double v) { return lowpass_.b0 * (notch_.b0 * v + c.notch.z1) + c.lowpass.z1; };
    double v = -(pd + c.integral + increment);
    double filtered = peek(v);
    // Conditional integration: do not integrate further into a limit the output already sits at.
    if ((filtered > lim && -increment > 0.0) || (filtered < -lim && -increment < 0.0)) {
      v = -(pd + c.integral);
    } else {
      c.integral += increment;
    }
    filtered = advance(lowpass_, c.lowpass, advance(notch_, c.notch, v));
    out.command_V[i] = bounded_command(filtered, lim, out.saturated);
  }
}

void PidController::track(const ControllerInput& in) noexcept {
  const double ts = options_.sample_time_s;
  const double tau = gains_.derivative_filter_s;
  bool rejected = false;
  for (std::size_t i = 0; i < static_cast<std::size_t>(options_.channels); ++i) {
    Channel& c = ch_[i];
    double y = i < in.sensor_V.size ? in.sensor_V[i] : kNoValue;
    y = accept_sensor_value(y, options_.sensor_limit_V, c.last_good_y, rejected);
    c.derivative = (tau * c.derivative + (y - c.previous_y)) / (tau + ts);
    c.previous_y = y;
  }
}

void PidController::start_from(const ChannelVector& start_V) noexcept {
  // The steady state of a transposed direct form II section at a constant input and output v (unit DC
  // gain): z2 = (b2 - a2) v, z1 = (b1 - a1) v + z2.
  auto steady = [](const Biquad& f, double v) {
    BiquadState z;
    z.z2 = (f.b2 - f.a2) * v;
    z.z1 = (f.b1 - f.a1) * v + z.z2;
    return z;
  };
  for (std::size_t i = 0; i < static_cast<std::size_t>(options_.channels); ++i) {
    Channel& c = ch_[i];
    const double v = i < start_V.size && std::isfinite(start_V[i]) ? start_V[i] : 0.0;
    // v = -(kp y + I + kd D) at the input update() saw last.
    c.integral = -v - gains_.kp * c.previous_y - gains_.kd * c.derivative;
    c.notch = steady(notch_, v);
    c.lowpass = steady(lowpass_, v);
  }
  active_ = true;
}

void PidController::deactivate() noexcept {
  active_ = false;
  ch_.fill(Channel{});
}

numerics::StateSpace PidController::to_state_space() const {
  // Per channel: states (I[k-1], D[k-1], y[k-1]) of the recursion in the header, then each active
  // biquad in series, as states (z1, z2):  out = z1 + b0 v;  z1' = -a1 z1 + z2 + (b1 - a1 b0) v;
  // z2' = -a2 z1 + (b2 - a2 b0) v.
  const double ts = options_.sample_time_s;
  const double tau = gains_.derivative_filter_s;
  const double a = tau / (tau + ts);
  const double c = 1.0 / (tau + ts);
  Eigen::MatrixXd Ac{{1.0, 0.0, 0.0}, {0.0, a, -c}, {0.0, 0.0, 0.0}};
  Eigen::MatrixXd Bc{{gains_.ki * ts}, {c}, {1.0}};
  Eigen::MatrixXd Cc{{-1.0, -gains_.kd * a, gains_.kd * c}};
  Eigen::MatrixXd Dc{{-(gains_.kp + gains_.ki * ts + gains_.kd * c)}};
  auto append = [&](const Biquad& f) {
    const Eigen::Index n = Ac.rows();
    const double g1 = f.b1 - f.a1 * f.b0, g2 = f.b2 - f.a2 * f.b0;
    Eigen::MatrixXd A2 = Eigen::MatrixXd::Zero(n + 2, n + 2), B2(n + 2, 1), C2(1, n + 2);
    A2.topLeftCorner(n, n) = Ac;
    A2.block(n, 0, 1, n) = g1 * Cc;
    A2.block(n + 1, 0, 1, n) = g2 * Cc;
    A2(n, n) = -f.a1;
    A2(n, n + 1) = 1.0;
    A2(n + 1, n) = -f.a2;
    B2.topRows(n) = Bc;
    B2(n, 0) = g1 * Dc(0, 0);
    B2(n + 1, 0) = g2 * Dc(0, 0);
    C2.leftCols(n) = f.b0 * Cc;
    C2(0, n) = 1.0;
    C2(0, n + 1) = 0.0;
    Ac = A2;
    Bc = B2;
    Cc = C2;
    Dc *= f.b0;
  };
  if (gains_.notch_hz > 0.0) append(notch_);
  if (gains_.lowpass_hz > 0.0) append(lowpass_);
  const auto per = Ac.rows();
  const int m = options_.channels;
  numerics::StateSpace s;
  s.Ts = ts;
  s.A = Eigen::MatrixXd::Zero(per * m, per * m);
  s.B = Eigen::MatrixXd::Zero(per * m, m);
  s.C = Eigen::MatrixXd::Zero(m, per * m);
  s.D = Eigen::MatrixXd::Zero(m, m);
  for (int i = 0; i < m; ++i) {
    s.A.block(per * i, per * i, per, per) = Ac;
    s.B.block(per * i, i, per, 1) = Bc;
    s.C.block(i, per * i, 1, per) = Cc;
    s.D(i, i) = Dc(0, 0);
  }
  return s;
}

std::optional<numerics::StateSpace> PidController::linear_model() const {
  if (!configured_) throw std::logic_error("PidController::linear_model: configure() first");
  return to_state_space();
}

}  // namespace amb::control
