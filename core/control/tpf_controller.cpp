#include "core/control/tpf_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/config/toml_reader.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/riccati.hpp"
#include "core/util/error.hpp"

namespace amb::control {
namespace {

[[noreturn]] void bad_option(const std::string& field, double value, const std::string& why) {
  throw ConfigError("controller." + field + " = " + config::format_number(value) + ": " + why);
}

}  // namespace

TpfOptions::Predictor parse_tpf_predictor(const std::string& name) {
  if (name == "truncated") return TpfOptions::Predictor::kTruncated;
  if (name == "full") return TpfOptions::Predictor::kFull;
  throw ConfigError("controller.predictor = \"" + name + "\": must be \"truncated\" or \"full\"");
}

const char* to_string(TpfOptions::Predictor p) {
  return p == TpfOptions::Predictor::kFull ? "full" : "truncated";
}

TpfGain load_tpf_gain(const std::string& path) {
  const numerics::MatReader r(path);
  TpfGain g;
  g.file = path;
  g.A = r.matrix("A");
  g.B = r.matrix("B");
  g.K = r.matrix("K");
  g.delay_bound_s = r.scalar("Dbar");
  g.alpha = r.scalar("alpha");
  g.omega = r.scalar("omega");
  const auto n = g.A.rows(), m = g.B.cols();
  if (g.A.cols() != n || g.B.rows() != n || g.K.rows() != m || g.K.cols() != n) {
    throw ConfigError(path + ": A is " + std::to_string(g.A.rows()) + "x" + std::to_string(g.A.cols()) +
                      ", B " + std::to_string(g.B.rows()) + "x" + std::to_string(g.B.cols()) + ", K " +
                      std::to_string(g.K.rows()) + "x" + std::to_string(g.K.cols()) +
                      ": expected A n x n, B n x m, K m x n");
  }
  return g;
}

TpfAxisDesign design_tpf_axis(const numerics::StateSpace& plant, const Eigen::MatrixXd& K,
                              const TpfOptions& o) {
  plant.validate();
  const int n = plant.states(), m = plant.inputs(), p = plant.outputs();
  if (K.rows() != m || K.cols() != n) {
    throw ConfigError("TPF gain K is " + std::to_string(K.rows()) + "x" + std::to_string(K.cols()) +
                      ", the design model needs " + std::to_string(m) + "x" + std::to_string(n));
  }
  if (o.loop_delay_steps < 1 || o.loop_delay_steps > 1000) {
    bad_option("design_loop_delay_steps", o.loop_delay_steps, "must be in [1, 1000]");
  }
  if (!(o.sample_time_s > 0.0) || !std::isfinite(o.sample_time_s))
    bad_option("sample_time_s", o.sample_time_s, "must be > 0");
  if (!(o.process_noise > 0.0) || !std::isfinite(o.process_noise))
    bad_option("process_noise", o.process_noise, "must be > 0");
  if (!(o.sensor_noise > 0.0) || !std::isfinite(o.sensor_noise))
    bad_option("sensor_noise", o.sensor_noise, "must be > 0");
  const double nyquist_hz = 0.5 / o.sample_time_s;
  if (!(o.notch_hz >= 0.0 && o.notch_hz < nyquist_hz)) {
    bad_option("notch_hz", o.notch_hz, "must be in [0, Nyquist = " + config::format_number(nyquist_hz) + ")");
  }
  if (!(o.notch_quality > 0.0) || !std::isfinite(o.notch_quality))
    bad_option("notch_quality", o.notch_quality, "must be > 0");
  if (!(o.integral_gain >= 0.0) || !std::isfinite(o.integral_gain))
    bad_option("integral_gain", o.integral_gain, "must be >= 0");
  if (!(o.disturbance_noise >= 0.0) || !std::isfinite(o.disturbance_noise))
    bad_option("disturbance_noise", o.disturbance_noise, "must be >= 0");

  TpfAxisDesign d;
  d.Ts = o.sample_time_s;
  d.L = o.loop_delay_steps;
  d.ki = o.integral_gain;
  const auto dz = numerics::c2d_zoh(plant.A, plant.B, d.Ts);
  d.Phi = dz.Ad;
  d.Gamma = dz.Bd;
  d.C = plant.C;
  // The predictor e^{A D} with D = L Ts (5.5b).
  d.Kp = K * numerics::expm(plant.A * (d.L * d.Ts));
  if (o.predictor == TpfOptions::Predictor::kFull) {
    // Block j weighs u[k-L+j], which still acts for L-j samples after it reaches the plant: K Phi^{L-1-j}
    // Gamma.
    d.Kb = Eigen::MatrixXd::Zero(m, d.L * m);
    Eigen::MatrixXd PhiPowGamma = d.Gamma;  // Phi^i Gamma, i = 0, 1, ...
    for (int j = d.L - 1; j >= 0; --j) {
      d.Kb.middleCols(j * m, m) = K * PhiPowGamma;
      PhiPowGamma = d.Phi * PhiPowGamma;
    }
  }
  const Eigen::MatrixXd Rn = Eigen::MatrixXd::Identity(p, p) * o.sensor_noise;
  if (o.disturbance_noise > 0.0) {
    // Input disturbance d as m more states: x' = Phi x + Gamma (u + d), d' = d + w_d.
    const int na = n + m;
    Eigen::MatrixXd Phi = Eigen::MatrixXd::Identity(na, na), Gamma = Eigen::MatrixXd::Zero(na, m);
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(p, na), G = Eigen::MatrixXd::Zero(na, 2 * m);
    Phi.topLeftCorner(n, n) = d.Phi;
    Phi.topRightCorner(n, m) = d.Gamma;
    Gamma.topRows(n) = d.Gamma;
    C.leftCols(n) = d.C;
    G.topLeftCorner(n, m) = d.Gamma;
    G.bottomRightCorner(m, m).setIdentity();
    Eigen::MatrixXd Qn = Eigen::MatrixXd::Zero(2 * m, 2 * m);
    Qn.diagonal().head(m).setConstant(o.process_noise);
    Qn.diagonal().tail(m).setConstant(o.disturbance_noise);
    d.M = numerics::dkalman(Phi, G, C, Qn, Rn).M;
    // The command cancels d where it acts; the full predictor also carries d's effect over the horizon.
    Eigen::MatrixXd Kd = -Eigen::MatrixXd::Identity(m, m);
    if (o.predictor == TpfOptions::Predictor::kFull) {
      Eigen::MatrixXd PhiPowGamma = d.Gamma;
      for (int i = 0; i < d.L; ++i) {
        Kd += K * PhiPowGamma;
        PhiPowGamma = d.Phi * PhiPowGamma;
      }
    }
    Eigen::MatrixXd Kp(m, na);
    Kp << d.Kp, Kd;
    d.Kp = std::move(Kp);
    d.Phi = std::move(Phi);
    d.Gamma = std::move(Gamma);
    d.C = std::move(C);
  } else {
    const Eigen::MatrixXd Qn = Eigen::MatrixXd::Identity(m, m) * o.process_noise;
    d.M = numerics::dkalman(d.Phi, d.Gamma, d.C, Qn, Rn).M;
  }
  if (o.notch_hz > 0.0) d.notch = notch_biquad(o.notch_hz, o.notch_quality, d.Ts);
  return d;
}

numerics::StateSpace to_state_space(const TpfAxisDesign& d) {
  const int n = static_cast<int>(d.Phi.rows()), m = static_cast<int>(d.Gamma.cols()),
            p = static_cast<int>(d.C.rows());
  const int L = d.L, nb = L * m, nq = d.ki > 0.0 ? p : 0;
  const bool notch = !d.notch.is_identity();
  const int nn = notch ? 2 * p : 0;
  const int ib = n, iq = n + nb, in = n + nb + nq, N = n + nb + nq + nn;
  // Notch per channel (transposed direct form II): y_n = b0 y + z1; z1' = b1 y - a1 y_n + z2;
  // z2' = b2 y - a2 y_n. Written as y_n = Cn z + Dn y over the notch states z.
  Eigen::MatrixXd An = Eigen::MatrixXd::Zero(nn, nn), Bn = Eigen::MatrixXd::Zero(nn, p);
  Eigen::MatrixXd Cn = Eigen::MatrixXd::Zero(p, nn), Dn = Eigen::MatrixXd::Identity(p, p);
  if (notch) {
    const auto& [b0, b1, b2, a1, a2] = d.notch;
    for (int c = 0; c < p; ++c) {  // the realisation of biquad.hpp per channel
      const int z1 = 2 * c, z2 = 2 * c + 1;
      Cn(c, z1) = 1.0;
      Dn(c, c) = b0;
      An(z1, z1) = -a1;
      An(z1, z2) = 1.0;
      Bn(z1, c) = b1 - a1 * b0;
      An(z2, z1) = -a2;
      Bn(z2, c) = b2 - a2 * b0;
    }
  }
  // y_n as a function of the controller state s and the input y: y_n = Yn_s s + Dn y.
  Eigen::MatrixXd Yn_s = Eigen::MatrixXd::Zero(p, N);
  if (notch) Yn_s.middleCols(in, nn) = Cn;
  // xf = xp + M (y_n - C xp)
  Eigen::MatrixXd Xf_s = Eigen::MatrixXd::Zero(n, N);
  Xf_s.leftCols(n) = Eigen::MatrixXd::Identity(n, n) - d.M * d.C;
  Xf_s += d.M * Yn_s;
  const Eigen::MatrixXd Xf_y = d.M * Dn;
  // u = Kp xf - ki q
  Eigen::MatrixXd U_s = d.Kp * Xf_s;
  if (d.Kb.size() > 0) U_s.middleCols(ib, nb) += d.Kb;
  if (nq > 0) U_s.middleCols(iq, nq) -= d.ki * Eigen::MatrixXd::Identity(m, p);
  const Eigen::MatrixXd U_y = d.Kp * Xf_y;

  numerics::StateSpace s;
  s.Ts = d.Ts;
  s.A = Eigen::MatrixXd::Zero(N, N);
  s.B = Eigen::MatrixXd::Zero(N, p);
  // xp' = Phi xf + Gamma b_oldest
  s.A.topRows(n) = d.Phi * Xf_s;
  s.A.block(0, ib, n, m) += d.Gamma;
  s.B.topRows(n) = d.Phi * Xf_y;
  // commands in flight, oldest first: b_i' = b_{i+1}, newest' = u
  for (int i = 0; i + 1 < L; ++i) s.A.block(ib + i * m, ib + (i + 1) * m, m, m).setIdentity();
  s.A.middleRows(ib + (L - 1) * m, m) = U_s;
  s.B.middleRows(ib + (L - 1) * m, m) = U_y;
  // q' = q + Ts y_n
  if (nq > 0) {
    s.A.block(iq, iq, nq, nq).setIdentity();
    s.A.middleRows(iq, nq) += d.Ts * Yn_s;
    s.B.middleRows(iq, nq) = d.Ts * Dn;
  }
  if (notch) {
    s.A.block(in, in, nn, nn) = An;
    s.B.middleRows(in, nn) = Bn;
  }
  s.C = U_s;
  s.D = U_y;
  return s;
}

Eigen::MatrixXd forecast_map(const TpfAxisDesign& d, int steps) {
  const auto n = d.Phi.rows(), m = d.Gamma.cols(), p = d.C.rows();
  const auto L = static_cast<Eigen::Index>(d.L);
  const Eigen::Index nq = d.ki > 0.0 ? p : 0;
  const Eigen::Index nz = n + L * m + nq;
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(steps * m, nz);
  for (Eigen::Index j = 0; j < nz; ++j) {
    Eigen::VectorXd z = Eigen::VectorXd::Unit(nz, j);
    Eigen::VectorXd xp = z.head(n);
    Eigen::MatrixXd flight = z.segment(n, L * m).reshaped(m, L);  // column 0: the oldest
    const Eigen::VectorXd q = z.tail(nq);
    for (int i = 0; i < steps; ++i) {
      Eigen::VectorXd u = d.Kp * xp;  // xf = xp: no innovation
      if (d.Kb.size() > 0) u += d.Kb * flight.reshaped();
      if (nq > 0) u -= d.ki * q;
      F.block(i * m, j, m, 1) = u;
      xp = d.Phi * xp + d.Gamma * flight.col(0);  // the plant gets the oldest command in flight
      for (Eigen::Index c = 0; c + 1 < L; ++c) flight.col(c) = flight.col(c + 1);
      flight.col(L - 1) = u;
    }
  }
  return F;
}

TpfController::TpfController(TpfAxisDesign design, std::vector<std::vector<int>> axes, int channels,
                             double command_limit_V, double sensor_limit_V)
    : d_(std::move(design)),
      axes_(std::move(axes)),
      channels_(channels),
      command_limit_V_(command_limit_V),
      sensor_limit_V_(sensor_limit_V) {}

void TpfController::configure() {
  const int n = static_cast<int>(d_.Phi.rows()), m = static_cast<int>(d_.Gamma.cols()),
            p = static_cast<int>(d_.C.rows());
  if (m != p)
    throw std::invalid_argument("TpfController: the axis model must have as many inputs as outputs");
  if (channels_ < 1 || channels_ > static_cast<int>(kMaxChannels)) {
    throw std::invalid_argument("TpfController: 1 to 8 channels");
  }
  std::vector<bool> used(static_cast<std::size_t>(channels_), false);
  for (const auto& a : axes_) {
    if (static_cast<int>(a.size()) != p)
      throw std::invalid_argument("TpfController: an axis lists the wrong number of channels");
    for (int c : a) {
      if (c < 0 || c >= channels_ || used[static_cast<std::size_t>(c)]) {
        throw std::invalid_argument("TpfController: axis channel " + std::to_string(c) +
                                    " out of range or repeated");
      }
      used[static_cast<std::size_t>(c)] = true;
    }
  }
  state_.assign(axes_.size(), Axis{});
  for (auto& s : state_) {
    s.xp = Eigen::VectorXd::Zero(n);
    s.xf = Eigen::VectorXd::Zero(n);
    s.e = Eigen::VectorXd::Zero(p);
    s.u = Eigen::VectorXd::Zero(m);
    s.q = Eigen::VectorXd::Zero(p);
    s.y = Eigen::VectorXd::Zero(p);
    s.buffer = Eigen::MatrixXd::Zero(m, d_.L);
    s.notch_z.assign(static_cast<std::size_t>(p), BiquadState{});
    s.history = Eigen::MatrixXd::Zero(m, kHistory);
    s.assumed = Eigen::VectorXd::Zero(m);
  }
  buffer_step_.assign(static_cast<std::size_t>(d_.L), -1);
  history_step_.assign(static_cast<std::size_t>(kHistory), -1);
  max_forecast_ = static_cast<int>(kMaxForecastValues) / channels_;
  forecast_map_ = forecast_map(d_, max_forecast_);
  for (auto& s : state_) {
    s.z = Eigen::VectorXd::Zero(forecast_map_.cols());
    s.f = Eigen::VectorXd::Zero(forecast_map_.rows());
  }
}

void TpfController::activate() {
  for (auto& s : state_) {
    s.xp.setZero();
    s.q.setZero();
    s.buffer.setZero();
    for (auto& z : s.notch_z) z = BiquadState{};
    s.head = 0;
    s.history.setZero();
    s.assumed.setZero();
  }
  std::fill(buffer_step_.begin(), buffer_step_.end(), -1);
  std::fill(history_step_.begin(), history_step_.end(), -1);
  assumed_step_ = -1;
  last_good_y_ = ChannelVector{};
  active_ = true;
}

void TpfController::update(const ControllerInput& in, ControllerOutput& out) noexcept {
  out.command_V.size = static_cast<std::size_t>(channels_);
  out.saturated = false;
  out.input_rejected = false;
  for (int c = 0; c < channels_; ++c) out.command_V[static_cast<std::size_t>(c)] = 0.0;
  if (!active_) return;
  // What the plant really held over the last interval, if the rig says and it is not what the prediction
  // assumed: the prediction made then is corrected by the difference (exact for the linear model).
  // (-1 says nothing: no command yet, or a rig that does not report.)
  // Where the sample carries the voltages themselves (the rig's fallback or a blend may have acted, not
  // one of our commands), those are the truth; else the command the from_step names, from the history.
  const std::int64_t f = in.last_applied_from_step;
  const bool voltages = in.applied_command_V.size >= static_cast<std::size_t>(channels_);
  const bool correct = !voltages && f >= 0 && f != assumed_step_ &&
                       history_step_[static_cast<std::size_t>(f % kHistory)] == f;
  for (std::size_t a = 0; a < axes_.size(); ++a) {
    Axis& s = state_[a];
    if (voltages) {
      bool differs = false;
      const auto& ch = axes_[a];
      for (std::size_t i = 0; i < ch.size(); ++i) {
        const double v = in.applied_command_V[static_cast<std::size_t>(ch[i])];
        s.e[static_cast<Eigen::Index>(i)] = std::isfinite(v) ? v - s.assumed[static_cast<Eigen::Index>(i)] : 0.0;
        differs = differs || s.e[static_cast<Eigen::Index>(i)] != 0.0;
      }
      if (differs) s.xp.noalias() += d_.Gamma * s.e;  // s.e is scratch here: overwritten below
    } else if (correct) {
      s.xp.noalias() += d_.Gamma * (s.history.col(f % kHistory) - s.assumed);
    }
    const auto& ch = axes_[a];
    const int p = static_cast<int>(ch.size());
    std::uint32_t missing = 0;  // bit i: channel i of the axis has no trusted value in this sample
    for (int i = 0; i < p; ++i) {
      const auto c = static_cast<std::size_t>(ch[static_cast<std::size_t>(i)]);
      const double raw = c < in.sensor_V.size ? in.sensor_V[c] : kNoValue;
      bool rejected = false;
      const double y = accept_sensor_value(raw, sensor_limit_V_, last_good_y_[c], rejected);
      if (rejected) missing |= 1u << i;
      out.input_rejected = out.input_rejected || rejected;
      s.y[i] = advance(d_.notch, s.notch_z[static_cast<std::size_t>(i)], y);
    }
    s.e.noalias() = s.y - d_.C * s.xp;
    // A channel without a value corrects nothing: the observer predicts through it (a sample lost on the
    // cable, answered blind by the shore's catch-up, or one rejected as untrusted).
    for (int i = 0; i < p; ++i)
      if ((missing >> i) & 1u) s.e[i] = 0.0;
    s.xf = s.xp;
    s.xf.noalias() += d_.M * s.e;
    s.u.noalias() = d_.Kp * s.xf;
    if (d_.Kb.size() > 0) {
      // The commands in flight, oldest (u[k-L], at head) first.
      for (int j = 0; j < d_.L; ++j) {
        const auto m = s.buffer.rows();
        s.u.noalias() += d_.Kb.middleCols(j * m, m) * s.buffer.col((s.head + j) % d_.L);
      }
    }
    if (d_.ki > 0.0) s.u.noalias() -= d_.ki * s.q;
    bool saturated = false;
    for (int i = 0; i < p; ++i) {
      const double v = bounded_command(s.u[i], command_limit_V_, saturated);
      s.u[i] = v;
      out.command_V[static_cast<std::size_t>(ch[static_cast<std::size_t>(i)])] = v;
    }
    out.saturated = out.saturated || saturated;
    // Conditional integration against windup: hold the integral while the command is clipped.
    if (d_.ki > 0.0 && !saturated) s.q.noalias() += d_.Ts * s.y;
    // The plant gets u[k-L] over this sample; then that slot takes u[k].
    s.xp.noalias() = d_.Phi * s.xf;
    s.xp.noalias() += d_.Gamma * s.buffer.col(s.head);
    s.assumed = s.buffer.col(s.head);
    s.buffer.col(s.head) = s.u;
    s.history.col(in.step % kHistory) = s.u;
    if (a + 1 == axes_.size()) {
      assumed_step_ = buffer_step_[static_cast<std::size_t>(s.head)];
      buffer_step_[static_cast<std::size_t>(s.head)] = in.step;
      history_step_[static_cast<std::size_t>(in.step % kHistory)] = in.step;
    }
    s.head = (s.head + 1) % d_.L;
  }
}

int TpfController::forecast(int steps, std::span<double> out) noexcept {
  if (!active_ || steps <= 0) return 0;
  steps = std::min({steps, max_forecast_, static_cast<int>(out.size()) / channels_});
  const auto n = d_.Phi.rows(), m = d_.Gamma.cols();
  const auto rows = static_cast<Eigen::Index>(steps) * m;
  for (std::size_t a = 0; a < axes_.size(); ++a) {
    Axis& s = state_[a];
    s.z.head(n) = s.xp;
    for (int j = 0; j < d_.L; ++j) s.z.segment(n + j * m, m) = s.buffer.col((s.head + j) % d_.L);
    if (d_.ki > 0.0) s.z.tail(s.q.size()) = s.q;
    s.f.head(rows).noalias() = forecast_map_.topRows(rows) * s.z;
    const auto& ch = axes_[a];
    bool saturated = false;
    for (int i = 0; i < steps; ++i)
      for (Eigen::Index j = 0; j < m; ++j)
        out[static_cast<std::size_t>(i * channels_ + ch[static_cast<std::size_t>(j)])] =
            bounded_command(s.f[i * m + j], command_limit_V_, saturated);
  }
  return steps;
}

void TpfController::deactivate() noexcept { active_ = false; }

std::optional<numerics::StateSpace> TpfController::linear_model() const {
  const numerics::StateSpace axis = to_state_space(d_);
  const int na = axis.states(), p = axis.inputs();
  const int A = static_cast<int>(axes_.size());
  numerics::StateSpace s;
  s.Ts = axis.Ts;
  s.A = Eigen::MatrixXd::Zero(A * na, A * na);
  s.B = Eigen::MatrixXd::Zero(A * na, channels_);
  s.C = Eigen::MatrixXd::Zero(channels_, A * na);
  s.D = Eigen::MatrixXd::Zero(channels_, channels_);
  for (int a = 0; a < A; ++a) {
    s.A.block(a * na, a * na, na, na) = axis.A;
    const auto& ch = axes_[static_cast<std::size_t>(a)];
    for (int i = 0; i < p; ++i) {
      const int ci = ch[static_cast<std::size_t>(i)];
      s.B.block(a * na, ci, na, 1) = axis.B.col(i);
      s.C.block(ci, a * na, 1, na) = axis.C.row(i);
      for (int j = 0; j < p; ++j) s.D(ci, ch[static_cast<std::size_t>(j)]) = axis.D(i, j);
    }
  }
  return s;
}

}  // namespace amb::control
