#include "core/control/dre_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/util/error.hpp"

namespace amb::control {

DreMethod parse_dre_method(const std::string& name) {
  if (name == "dre") return DreMethod::kDre;
  if (name == "frozen") return DreMethod::kFrozen;
  if (name == "table") return DreMethod::kTable;
  throw ConfigError("controller.regulator.method = \"" + name +
                    "\": must be \"constant\", \"dre\", \"frozen\" or \"table\"");
}

const char* to_string(DreMethod m) {
  switch (m) {
    case DreMethod::kFrozen:
      return "frozen";
    case DreMethod::kTable:
      return "table";
    default:
      return "dre";
  }
}

DreRegulatorController::DreRegulatorController(DreDesign design, int channels, double command_limit_V,
                                               double sensor_limit_V)
    : d_(std::move(design)),
      channels_(channels),
      command_limit_V_(command_limit_V),
      sensor_limit_V_(sensor_limit_V) {}

void DreRegulatorController::configure() {
  const auto n = d_.Phi.rows(), m = d_.Gamma.cols(), p = d_.C.rows();
  const long sw = 2L * d_.planes, sd = d_.Pd_d.cols(), s = sw + sd, nz = d_.mode.size();
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("DreRegulatorController: ") + what);
  };
  require(d_.Phi.cols() == n && d_.Gamma.rows() == n && d_.C.cols() == n, "Phi, Gamma, C do not agree on n");
  require(m == p && m == channels_, "the model needs as many inputs and outputs as channels");
  require(channels_ >= 1 && channels_ <= static_cast<int>(kMaxChannels), "1 to 8 channels");
  require(d_.Pd0.rows() == n && d_.Pd0.cols() == sw && d_.Pd1.rows() == n && d_.Pd1.cols() == sw &&
              d_.Pd2.rows() == n && d_.Pd2.cols() == sw && d_.Pd_d.rows() == n,
          "Pd0, Pd1, Pd2, Pd_d must be n x s");
  require(!d_.grid_speed_rad_s.empty() && d_.M_grid.size() == d_.grid_speed_rad_s.size() &&
              d_.Kw0_grid.size() == d_.grid_speed_rad_s.size(),
          "one M and one Kw0 per grid speed");
  for (std::size_t i = 0; i < d_.M_grid.size(); ++i) {
    require(d_.M_grid[i].rows() == n + s && d_.M_grid[i].cols() == p, "M must be (n + s) x p");
    require(d_.Kw0_grid[i].rows() == m && d_.Kw0_grid[i].cols() == s, "Kw0 must be m x s");
    require(i == 0 || d_.grid_speed_rad_s[i] > d_.grid_speed_rad_s[i - 1], "grid speeds must ascend");
  }
  require(d_.Kx.rows() == m && d_.Kx.cols() == n, "Kx must be m x n");
  require(d_.theta.rows() == nz && d_.theta.cols() == d_.planes, "theta must be nz x planes");
  require(d_.W.rows() == n && d_.W.cols() == nz && d_.H_R.rows() == m && d_.H_R.cols() == nz &&
              d_.H_K.rows() == m && d_.H_K.cols() == nz && d_.H_C.rows() == p && d_.H_C.cols() == nz &&
              d_.H_e.rows() == p && d_.H_e.cols() == nz,
          "W, H_R, H_K, H_C, H_e must have nz columns");
  require(d_.R0.rows() == m && d_.R0.cols() == sw, "R0 must be m x s_w");
  require(d_.L >= 1, "L must be >= 1");
  require(d_.Kb.size() == 0 || (d_.Kb.rows() == m && d_.Kb.cols() == d_.L * m), "Kb must be m x (L m)");
  require(d_.method != DreMethod::kTable || d_.table_step_rad_s > 0.0, "the table needs a step > 0");
  require(d_.bounded.empty() || static_cast<long>(d_.bounded.size()) == nz, "bounded must be empty or nz");
  for (long j = 0; j < nz; ++j)
    require(d_.mode[j].real() < 0.0 || is_bounded(j), "F must be Hurwitz outside the bounded modes");
  xp_ = Eigen::VectorXd::Zero(n);
  xf_ = Eigen::VectorXd::Zero(n);
  scratch_ = Eigen::VectorXd::Zero(n);
  wp_ = Eigen::VectorXd::Zero(s);
  wf_ = Eigen::VectorXd::Zero(s);
  e_ = Eigen::VectorXd::Zero(p);
  u_ = Eigen::VectorXd::Zero(m);
  qi_ = Eigen::VectorXd::Zero(p);
  y_ = Eigen::VectorXd::Zero(p);
  M_ = d_.M_grid.front();
  Kw0_ = d_.Kw0_grid.front();
  q_ = Eigen::MatrixXcd::Zero(nz, d_.planes);
  decay_ = Eigen::VectorXcd(nz);
  for (long j = 0; j < nz; ++j) decay_[j] = std::exp(d_.mode[j] * d_.Ts);
  hR_ = Eigen::VectorXcd::Zero(m);
  hK_ = Eigen::VectorXcd::Zero(m);
  hC_ = Eigen::VectorXcd::Zero(p);
  io_.configure(static_cast<int>(m), d_.L);
}

void DreRegulatorController::activate() {
  xp_.setZero();
  wp_.setZero();
  wf_.setZero();
  qi_.setZero();
  q_.setZero();
  io_.reset();
  omega_ = 0.0;
  started_ = false;
  active_ = true;
}

void DreRegulatorController::schedule(double omega) noexcept {
  const auto& g = d_.grid_speed_rad_s;
  const std::size_t last = g.size() - 1;
  if (omega <= g.front() || last == 0) {
    M_ = d_.M_grid.front();
    Kw0_ = d_.Kw0_grid.front();
    return;
  }
  if (omega >= g[last]) {
    M_ = d_.M_grid[last];
    Kw0_ = d_.Kw0_grid[last];
    return;
  }
  const auto it = std::upper_bound(g.begin(), g.end(), omega);
  const auto i = static_cast<std::size_t>(it - g.begin());  // g[i-1] < omega <= g[i]
  const double a = (omega - g[i - 1]) / (g[i] - g[i - 1]);
  M_ = (1.0 - a) * d_.M_grid[i - 1];
  M_ += a * d_.M_grid[i];
  Kw0_ = (1.0 - a) * d_.Kw0_grid[i - 1];
  Kw0_ += a * d_.Kw0_grid[i];
}

void DreRegulatorController::update(const ControllerInput& in, ControllerOutput& out) noexcept {
  const int p = channels_;
  const auto n = d_.Phi.rows();
  const long sw = 2L * d_.planes;
  out.command_V.size = static_cast<std::size_t>(p);
  out.saturated = false;
  out.input_rejected = false;
  for (int c = 0; c < p; ++c) out.command_V[static_cast<std::size_t>(c)] = 0.0;
  if (!active_) return;
  // The speed: the measured one (the last finite one), or the table's node.
  double omega = std::isfinite(in.speed_rad_s) ? std::max(in.speed_rad_s, 0.0) : omega_;
  if (d_.method == DreMethod::kTable) omega = std::round(omega / d_.table_step_rad_s) * d_.table_step_rad_s;
  omega_ = omega;
  schedule(omega);
  // What the coils really held, when not what the prediction assumed (regulator_io.hpp).
  if (io_.applied_delta(in, e_)) xp_.noalias() += d_.Gamma * e_;
  bool rejected = false;
  const std::uint32_t missing = io_.read_sensors(in, d_.notch, sensor_limit_V_, y_, rejected);
  out.input_rejected = rejected;
  if (d_.state_feedback && static_cast<long>(in.design_truth.size()) == n + wf_.size()) {
    // State feedback: the plant's truth in place of the estimate (the observer then predicts from it), so
    // the observer's correction is not computed at all.
    const Eigen::Map<const Eigen::VectorXd> truth(in.design_truth.data(), n + wf_.size());
    xf_ = truth.head(n);
    wf_ = truth.tail(wf_.size());
  } else {
    e_ = y_;
    e_.noalias() -= d_.C * xp_;
    for (int i = 0; i < p; ++i)
      if ((missing >> i) & 1u) e_[i] = 0.0;
    xf_ = xp_;
    xf_.noalias() += M_.topRows(n) * e_;
    wf_ = wp_;
    wf_.noalias() += M_.bottomRows(wf_.size()) * e_;
  }

  // The DRE: Pi_beta(t_k) in the modes of F.
  const std::complex<double> iw(0.0, omega);
  const long nz = d_.mode.size();
  if (d_.method == DreMethod::kDre && started_) {
    const std::complex<double> turn = std::exp(iw * d_.Ts);
    for (int j = 0; j < d_.planes; ++j) {
      for (long i = 0; i < nz; ++i) {
        const std::complex<double> lam = d_.mode[i] + iw;
        if (is_bounded(i)) {
          // An anti-stable mode: integrated forward it would grow from any error, so it takes the bounded
          // solution of q' = lam q + theta at the speed of this sample. Its error against the exact one is
          // of order omega' / |lam|^2 of it (1000 rpm/s on the rotor's rigid-body modes: about 1e-3).
          q_(i, j) = -d_.theta(i, j) / lam;
        } else {
          const std::complex<double> a = decay_[i] * turn;
          q_(i, j) = a * q_(i, j) + (a - 1.0) / lam * d_.theta(i, j);
        }
      }
    }
  } else {
    // The constant-speed solution at omega (frozen and table; the DRE's start).
    for (int j = 0; j < d_.planes; ++j)
      for (long i = 0; i < nz; ++i) q_(i, j) = -d_.theta(i, j) / (d_.mode[i] + iw);
    started_ = true;
  }

  const double sigma = regulator_switch(d_.on_step, d_.ramp_steps, in.step);
  u_.noalias() = d_.Kx * xf_;
  u_.noalias() += Kw0_ * wf_;
  if (d_.Kb.size() > 0) {
    const auto m = u_.size();
    for (int j = 0; j < d_.L; ++j) u_.noalias() += d_.Kb.middleCols(j * m, m) * io_.in_flight(j);
  }
  if (d_.ki > 0.0) u_.noalias() -= d_.ki * qi_;
  // (4.26b)'s regulator term and the integrator's 1X part, per plane: with wc = w_1 + i w_2 the plane's
  // estimate, a matrix X of columns (Re h, Im h) gives X w = Re(h conj(wc)).
  const double ar = omega * (d_.L + 0.5) * d_.Ts, af = d_.full_predictor ? omega * d_.L * d_.Ts : 0.0;
  const std::complex<double> rot_r = std::polar(1.0, ar), rot_f = std::polar(1.0, af);
  for (int j = 0; j < d_.planes; ++j) {
    const std::complex<double> wc(wf_[2 * j], wf_[2 * j + 1]);
    const std::complex<double> wr = rot_r * wc, wk = rot_f * wc;
    if (sigma > 0.0) {
      hR_.noalias() = d_.H_R * q_.col(j);
      hK_.noalias() = d_.H_K * q_.col(j);
      for (int i = 0; i < p; ++i) {
        const double r0 = d_.R0(i, 2 * j) * wr.real() + d_.R0(i, 2 * j + 1) * wr.imag();
        u_[i] += sigma * ((hR_[i] * std::conj(wr)).real() + r0 - (hK_[i] * std::conj(wk)).real());
      }
    }
  }
  bool saturated = false;
  for (int i = 0; i < p; ++i) {
    const double v = bounded_command(u_[i], command_limit_V_, saturated);
    u_[i] = v;
    out.command_V[static_cast<std::size_t>(i)] = v;
  }
  out.saturated = saturated;
  if (d_.ki > 0.0 && !saturated) {
    qi_.noalias() += d_.Ts * y_;
    if (sigma > 0.0) {
      for (int j = 0; j < d_.planes; ++j) {
        const std::complex<double> wc(wf_[2 * j], wf_[2 * j + 1]);
        hC_.noalias() = d_.H_C * q_.col(j);
        for (int i = 0; i < p; ++i) qi_[i] -= d_.Ts * sigma * (hC_[i] * std::conj(wc)).real();
      }
    }
  }
  // Prediction: the plant gets u[k-L] over this sample.
  scratch_.noalias() = d_.Phi * xf_;
  scratch_.noalias() += d_.Pd0 * wf_.head(sw);
  scratch_.noalias() += omega * (d_.Pd1 * wf_.head(sw));
  scratch_.noalias() += (omega * omega) * (d_.Pd2 * wf_.head(sw));
  if (d_.Pd_d.cols() > 0) scratch_.noalias() += d_.Pd_d * wf_.tail(d_.Pd_d.cols());
  scratch_.noalias() += d_.Gamma * io_.oldest();
  xp_.swap(scratch_);
  const double c = std::cos(omega * d_.Ts), s = std::sin(omega * d_.Ts);
  for (int j = 0; j < d_.planes; ++j) {
    const double w1 = wf_[2 * j], w2 = wf_[2 * j + 1];
    wp_[2 * j] = c * w1 - s * w2;
    wp_[2 * j + 1] = s * w1 + c * w2;
  }
  if (d_.Pd_d.cols() > 0) wp_.tail(d_.Pd_d.cols()) = wf_.tail(d_.Pd_d.cols());
  io_.push(u_, in.step);
}

void DreRegulatorController::deactivate() noexcept { active_ = false; }

namespace {
/// Columns (Re, Im) of H q_j per plane.
Eigen::MatrixXd planes_of(const Eigen::MatrixXcd& H, const Eigen::MatrixXcd& q) {
  Eigen::MatrixXd X(H.rows(), 2 * q.cols());
  for (long j = 0; j < q.cols(); ++j) {
    const Eigen::VectorXcd h = H * q.col(j);
    X.col(2 * j) = h.real();
    X.col(2 * j + 1) = h.imag();
  }
  return X;
}
}  // namespace

Eigen::MatrixXd DreRegulatorController::Pi() const { return planes_of(d_.W, q_); }
Eigen::MatrixXd DreRegulatorController::R() const { return planes_of(d_.H_R, q_) + d_.R0; }
Eigen::MatrixXd DreRegulatorController::residual() const { return planes_of(d_.H_e, q_); }

}  // namespace amb::control
