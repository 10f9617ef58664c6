#pragma once
// The rotor plant's truth as the state of the controller's design model, for state feedback in amb-sim
// ([controller.regulator] feedback = "state": the dissertation's figures 6.3-6.4, beside the output
// feedback of 6.5-6.6). The design model (3.12) has 36 states [x_m (20), x_d (16)] and the DRE regulator's
// observer adds the exosystem w (4: forces at NDEX, NDEY, DEX, DEY, entering by P = B_bearing) and the
// input disturbance d (0 or 4, V, entering by B). Per sample k:
//
//   x_m[k] = the plant's modal state (the same 20 modal coordinates as the design model's)
//   x_d[k] = Phi_dm x_m[k-1] + Phi_dd x_d[k-1] + Gamma_d u[k-1]     the design's own sampled gain + delay
//            model (3.11) of the measurement chain, driven by the true rotor (the x_d rows of the design's
//            Phi, Gamma); at the first sample the steady state of (3.11) at the true sensor displacement:
//            x_d[0] = -A_gd^{-1} B_gd C_sensor x_m[0]
//   w[k]   = E f[k]            f the plant's unbalance forces (x, y per plane), E such that B_bearing E and
//            B_unb have the same rigid-body modal forces (the same resultant force and moment: the lever
//            rule); the bending modes' part of the unbalance is left out (exosystem_residual()). Exact (E =
//            I, residual 0) for unbalance at the bearing planes. A least-squares fit over all 20 modal forces
//            was tried first: the bending modes dominate it and it kept 11 % and 8 % of a disk's force
//            where the lever rule puts 80 % and 20 %, so it is not used.
//   d      = the gravity as an equivalent input disturbance (constant), on the same rigid-body rows
//
// On the linear design model x_d[k] is exactly the model's (tests/backend/rotor_design_truth_test.cpp); on
// the plant the unbalance and gravity act on x_m inside a sample, which the step above leaves out of x_d (of
// order Ts^2 of the forces' displacement).
//
//   | matrix        | rows | cols |
//   |---------------|------|------|
//   | Phi           | n    | n    |   n = nm + 16: the design's sampled step (DreDesign::Phi, Gamma)
//   | Gamma         | n    | 4    |
//   | B_unbalance   | nm   | 2P   |   RotorContinuousModel::unbalance_input()
//   | gravity_force | nm   | 1    |   RotorContinuousModel::gravity_force()
//   | E             | 4    | 2P   |
#include <Eigen/Dense>
#include <cstdint>
#include <span>

#include "core/rotor/rotor_models.hpp"
#include "core/util/channels.hpp"

namespace amb::rotor {

class RotorDesignTruth {
 public:
  /// Not real-time. Throws std::invalid_argument when the shapes do not agree (n != nm + 16, ...).
  RotorDesignTruth(const RotorModels& models, const Eigen::MatrixXd& Phi, const Eigen::MatrixXd& Gamma,
                   const Eigen::MatrixXd& B_unbalance, const Eigen::VectorXd& gravity_force,
                   int disturbance_states);

  /// n + 4 + disturbance_states: [x; w; d].
  int size() const { return static_cast<int>(truth_.size()); }
  /// The next update() is a first sample (x_d at its steady state). Real-time safe.
  void reset() noexcept { started_ = false; }
  /// The design state at sample k from the plant's x_m[k] (nm), its unbalance forces f[k] (2P) and the
  /// command the coils held over [k-1, k) (ignored at the first sample). Returns a view of the internal
  /// buffer, valid until the next update(). REAL-TIME SAFE: no allocation.
  std::span<const double> update(std::span<const double> x_m, std::span<const double> f_N,
                                 const ChannelVector& held_V) noexcept;

  /// E (4 x 2P) and how exact it is over all modes: ||B_bearing E - B_unb||_F / ||B_unb||_F (0: the
  /// unbalance is at the bearing planes; else the bending modes' share), and the same for the gravity:
  /// ||B_m d - g|| / ||g||.
  const Eigen::MatrixXd& exosystem_map() const { return E_; }
  double exosystem_residual() const { return exo_residual_; }
  double gravity_residual() const { return gravity_residual_; }

 private:
  int nm_ = 0, nd_ = 16, sd_ = 0;
  Eigen::MatrixXd Phi_dm_, Phi_dd_, Gamma_d_, x_d0_, E_, C_sensor_;
  Eigen::VectorXd d_, truth_, x_m_prev_, x_d_, scratch_, u_;
  double exo_residual_ = 0.0, gravity_residual_ = 0.0;
  bool started_ = false;
};

}  // namespace amb::rotor
