#include "core/control/observer_feedback.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/numerics/discretize.hpp"
#include "core/numerics/riccati.hpp"

namespace amb::control {

ObserverFeedbackDesign design_delay_lqg(const numerics::StateSpace& plant, double Ts, int L, const LqgWeights& w) {
  plant.validate();
  if (L < 1) throw std::invalid_argument("design_delay_lqg: loop_delay_steps must be >= 1, got " + std::to_string(L));
  if (!(Ts > 0)) throw std::invalid_argument("design_delay_lqg: Ts must be > 0");
  const int n = plant.states(), m = plant.inputs(), p = plant.outputs();
  const int nq = static_cast<int>(w.integral.size());
  const bool full_q = w.state_matrix.size() > 0;
  if ((full_q ? (w.state_matrix.rows() != n || w.state_matrix.cols() != n) : w.state.size() != n) ||
      w.input.size() != m || (nq != 0 && nq != p)) {
    throw std::invalid_argument("design_delay_lqg: weight sizes do not match the plant");
  }
  const auto dz = numerics::c2d_zoh(plant.A, plant.B, Ts);
  ObserverFeedbackDesign d;
  d.Phi = dz.Ad;
  d.Gamma = dz.Bd;
  d.C = plant.C;
  d.Ts = Ts;
  d.loop_delay_steps = L;

  // Augmented z = [x; b_0..b_{L-1}; q], b_0 the oldest command (applied now).
  const int nb = L * m;
  const int nz = n + nb + nq;
  Eigen::MatrixXd Az = Eigen::MatrixXd::Zero(nz, nz);
  Eigen::MatrixXd Bz = Eigen::MatrixXd::Zero(nz, m);
  Az.block(0, 0, n, n) = d.Phi;
  Az.block(0, n, n, m) = d.Gamma;
  for (int i = 0; i + 1 < L; ++i) Az.block(n + i * m, n + (i + 1) * m, m, m).setIdentity();
  Bz.block(n + (L - 1) * m, 0, m, m).setIdentity();
  if (nq > 0) {
    Az.block(n + nb, 0, nq, n) = Ts * d.C;
    Az.block(n + nb, n + nb, nq, nq).setIdentity();
  }
  Eigen::MatrixXd Qz = Eigen::MatrixXd::Zero(nz, nz);
  if (full_q) {
    Qz.topLeftCorner(n, n) = w.state_matrix;
  } else {
    Qz.topLeftCorner(n, n) = w.state.asDiagonal();
  }
  Qz.block(n, n, nb, nb).diagonal().setConstant(w.buffer);
  if (nq > 0) Qz.bottomRightCorner(nq, nq) = w.integral.asDiagonal();
  const Eigen::MatrixXd Rz = w.input.asDiagonal();
  const auto lq = numerics::dlqr(Az, Bz, Qz, Rz);
  d.Kx = lq.K.leftCols(n);
  d.Kb = lq.K.middleCols(n, nb);
  d.Kq = nq > 0 ? Eigen::MatrixXd(lq.K.rightCols(nq)) : Eigen::MatrixXd::Zero(m, 0);

  const auto kf = numerics::dkalman(d.Phi, d.Gamma, d.C, w.process_noise, w.sensor_noise);
  d.M = kf.M;
  return d;
}

numerics::StateSpace to_state_space(const ObserverFeedbackDesign& d) {
  const int n = static_cast<int>(d.Phi.rows()), m = static_cast<int>(d.Gamma.cols()), p = static_cast<int>(d.C.rows());
  const int L = d.loop_delay_steps, nb = L * m, nq = static_cast<int>(d.Kq.cols());
  const int nc = n + nb + nq;
  // xf = (I - M C) xp + M y ;  u = -Kx xf - Kb b - Kq q
  const Eigen::MatrixXd IMC = Eigen::MatrixXd::Identity(n, n) - d.M * d.C;
  numerics::StateSpace s;
  s.Ts = d.Ts;
  s.A = Eigen::MatrixXd::Zero(nc, nc);
  s.B = Eigen::MatrixXd::Zero(nc, p);
  s.C = Eigen::MatrixXd::Zero(m, nc);
  s.D = -d.Kx * d.M;
  s.C.leftCols(n) = -d.Kx * IMC;
  s.C.middleCols(n, nb) = -d.Kb;
  if (nq > 0) s.C.rightCols(nq) = -d.Kq;
  // xp' = Phi xf + Gamma b0
  s.A.block(0, 0, n, n) = d.Phi * IMC;
  s.A.block(0, n, n, m) = d.Gamma;
  s.B.topRows(n) = d.Phi * d.M;
  // b' = shift, last = u
  for (int i = 0; i + 1 < L; ++i) s.A.block(n + i * m, n + (i + 1) * m, m, m).setIdentity();
  s.A.middleRows(n + (L - 1) * m, m) = s.C;
  s.B.middleRows(n + (L - 1) * m, m) = s.D;
  // q' = q + Ts y
  if (nq > 0) {
    s.A.block(n + nb, n + nb, nq, nq).setIdentity();
    s.B.bottomRows(nq) = d.Ts * Eigen::MatrixXd::Identity(nq, nq);
  }
  for (int i = 0; i < p; ++i) s.input_names.push_back("y" + std::to_string(i));
  for (int i = 0; i < m; ++i) s.output_names.push_back("u" + std::to_string(i));
  return s;
}

ObserverFeedbackController::ObserverFeedbackController(ObserverFeedbackDesign design, std::string name,
                                                       double command_limit_V, double sensor_limit_V)
    : d_(std::move(design)), name_(std::move(name)), command_limit_V_(command_limit_V), sensor_limit_V_(sensor_limit_V) {}

void ObserverFeedbackController::configure() {
  const int n = static_cast<int>(d_.Phi.rows()), m = static_cast<int>(d_.Gamma.cols()), p = static_cast<int>(d_.C.rows());
  if (m > static_cast<int>(kMaxChannels) || p > static_cast<int>(kMaxChannels)) {
    throw std::invalid_argument("ObserverFeedbackController: at most 8 inputs and outputs");
  }
  xp_ = Eigen::VectorXd::Zero(n);
  xf_ = Eigen::VectorXd::Zero(n);
  b_ = Eigen::VectorXd::Zero(d_.loop_delay_steps * m);
  q_ = Eigen::VectorXd::Zero(d_.Kq.cols());
  y_ = Eigen::VectorXd::Zero(p);
  e_ = Eigen::VectorXd::Zero(p);
  u_ = Eigen::VectorXd::Zero(m);
  last_good_y_ = Eigen::VectorXd::Zero(p);
  assumed_ = Eigen::VectorXd::Zero(m);
}

void ObserverFeedbackController::activate() {
  xp_.setZero();
  b_.setZero();
  q_.setZero();
  last_good_y_.setZero();
  assumed_.setZero();
  active_ = true;
}

void ObserverFeedbackController::update(const ControllerInput& in, ControllerOutput& out) noexcept {
  const int m = static_cast<int>(u_.size()), p = static_cast<int>(y_.size());
  const int L = d_.loop_delay_steps;
  out.command_V.size = static_cast<std::size_t>(m);
  out.saturated = false;
  out.input_rejected = false;
  if (!active_) {
    for (int i = 0; i < m; ++i) out.command_V[static_cast<std::size_t>(i)] = 0.0;
    return;
  }
  for (int i = 0; i < p; ++i) {
    const double v = static_cast<std::size_t>(i) < in.sensor_V.size ? in.sensor_V[static_cast<std::size_t>(i)] : kNoValue;
    y_[i] = accept_sensor_value(v, sensor_limit_V_, last_good_y_[i], out.input_rejected);
  }
  // What the plant really held over the last interval, when the rig reports the voltages (its fallback or
  // a blend may have acted in place of a command lost on the cable): the prediction made with the assumed
  // command is corrected by the difference, exact for the linear model (as TpfController does). Without
  // it a slow observer carries the difference for long after the shore is back in control.
  if (in.applied_command_V.size >= static_cast<std::size_t>(m)) {
    for (int i = 0; i < m; ++i) {
      const double v = in.applied_command_V[static_cast<std::size_t>(i)];
      if (std::isfinite(v) && v != assumed_[i]) xp_.noalias() += d_.Gamma.col(i) * (v - assumed_[i]);
    }
  }
  e_.noalias() = y_ - d_.C * xp_;
  xf_ = xp_;
  xf_.noalias() += d_.M * e_;
  u_.noalias() = -d_.Kx * xf_;
  u_.noalias() -= d_.Kb * b_;
  if (q_.size() > 0) u_.noalias() -= d_.Kq * q_;
  bool saturated = false;
  for (int i = 0; i < m; ++i) {
    const double v = bounded_command(u_[i], command_limit_V_, saturated);
    u_[i] = v;
    out.command_V[static_cast<std::size_t>(i)] = v;
  }
  out.saturated = saturated;
  // Integrate only while the command is not clipped (conditional integration against windup).
  if (q_.size() > 0 && !saturated) q_.noalias() += d_.Ts * y_;
  xp_.noalias() = d_.Phi * xf_;
  xp_.noalias() += d_.Gamma * b_.head(m);
  assumed_ = b_.head(m);
  for (int i = 0; i + 1 < L; ++i) b_.segment(i * m, m) = b_.segment((i + 1) * m, m);
  b_.segment((L - 1) * m, m) = u_;
}

void ObserverFeedbackController::deactivate() noexcept { active_ = false; }

}  // namespace amb::control
