#include "core/backend/rotor_design_truth.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace amb::rotor {

using Eigen::MatrixXd;
using Eigen::VectorXd;

RotorDesignTruth::RotorDesignTruth(const RotorModels& models, const MatrixXd& Phi, const MatrixXd& Gamma,
                                   const MatrixXd& B_unbalance, const VectorXd& gravity_force,
                                   int disturbance_states)
    : nm_(models.modal_states()), sd_(disturbance_states) {
  const numerics::StateSpace gd = gain_delay_model(models);
  nd_ = gd.states();
  const long n = nm_ + nd_;
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("RotorDesignTruth: " + what);
  };
  require(Phi.rows() == n && Phi.cols() == n && Gamma.rows() == n && Gamma.cols() == 4,
          "Phi, Gamma must be the design model's (" + std::to_string(n) + " states, 4 inputs)");
  require(B_unbalance.rows() == nm_ && B_unbalance.cols() % 2 == 0, "B_unbalance must be nm x 2P");
  require(gravity_force.size() == nm_, "gravity_force must have nm entries");
  require(sd_ == 0 || sd_ == 4, "disturbance_states must be 0 or 4");
  Phi_dm_ = Phi.bottomLeftCorner(nd_, nm_);
  Phi_dd_ = Phi.bottomRightCorner(nd_, nd_);
  Gamma_d_ = Gamma.bottomRows(nd_);
  C_sensor_ = models.C_sensor;
  x_d0_ = -gd.A.partialPivLu().solve(gd.B * models.C_sensor);  // nd x nm
  // The rigid-body modes: the two of least omega^2 per plane (the free-free rotor's zero frequencies), their
  // modal force rows (eta_x', eta_y').
  const int m = models.modes_kept;
  std::vector<int> order(static_cast<std::size_t>(m));
  for (int i = 0; i < m; ++i) order[static_cast<std::size_t>(i)] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return std::abs(models.modes.omega2[a]) < std::abs(models.modes.omega2[b]);
  });
  require(m >= 2, "the rotor needs its two rigid-body modes per plane");
  Eigen::MatrixXd S = MatrixXd::Zero(4, nm_);  // selects the rigid-body force rows
  for (int p = 0; p < 2; ++p)
    for (int i = 0; i < 2; ++i) S(2 * p + i, (2 * p + 1) * m + order[static_cast<std::size_t>(i)]) = 1.0;
  // The exosystem: the bearing-plane forces with the unbalance's force and moment (its rigid-body modal
  // forces exactly); the bending modes' part is what they leave out.
  const auto rigid = (S * models.B_bearing).partialPivLu();
  E_ = B_unbalance.cols() > 0 ? MatrixXd(rigid.solve(S * B_unbalance)) : MatrixXd::Zero(4, 0);
  const double bn = B_unbalance.norm();
  exo_residual_ = bn > 0.0 ? (models.B_bearing * E_ - B_unbalance).norm() / bn : 0.0;
  // The gravity as an input disturbance on the same rigid-body rows: B_m = the design's modal input per volt.
  const MatrixXd B_m = models.B_bearing * models.k_i.asDiagonal() * models.rig.amplifier.dc_gain_A_V;
  d_ = (S * B_m).partialPivLu().solve(S * gravity_force);
  const double gn = gravity_force.norm();
  gravity_residual_ = gn > 0.0 ? (B_m * d_ - gravity_force).norm() / gn : 0.0;
  truth_ = VectorXd::Zero(n + 4 + sd_);
  x_m_prev_ = VectorXd::Zero(nm_);
  x_d_ = VectorXd::Zero(nd_);
  scratch_ = VectorXd::Zero(nd_);
  u_ = VectorXd::Zero(4);
}

std::span<const double> RotorDesignTruth::update(std::span<const double> x_m, std::span<const double> f_N,
                                                 const ChannelVector& held_V) noexcept {
  const Eigen::Map<const VectorXd> xm(x_m.data(), nm_);
  if (!started_) {
    x_d_.noalias() = x_d0_ * xm;
    started_ = true;
  } else {
    for (int c = 0; c < 4; ++c) u_[c] = static_cast<std::size_t>(c) < held_V.size ? held_V[c] : 0.0;
    scratch_.noalias() = Phi_dd_ * x_d_;
    scratch_.noalias() += Phi_dm_ * x_m_prev_;
    scratch_.noalias() += Gamma_d_ * u_;
    x_d_.swap(scratch_);
  }
  x_m_prev_ = xm;
  truth_.head(nm_) = xm;
  truth_.segment(nm_, nd_) = x_d_;
  const long planes2 = std::min<long>(E_.cols(), static_cast<long>(f_N.size()));
  auto w = truth_.segment(nm_ + nd_, 4);
  w.setZero();
  for (long j = 0; j < planes2; ++j) w += f_N[static_cast<std::size_t>(j)] * E_.col(j);
  if (sd_ > 0) truth_.tail(sd_) = d_;
  return {truth_.data(), static_cast<std::size_t>(truth_.size())};
}

}  // namespace amb::rotor
