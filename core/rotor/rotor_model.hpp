#pragma once
// The flexible-rotor AMB rig as a simulated plant.
//
//   RotorContinuousModel  x' = f(t, x, u): the model (3.10) with the AMB force law (linear (3.4) or
//                          nonlinear (3.3)), gyroscopics at the profile's speed, unbalance (5.8),
//                          exciter forces, gravity and touchdown-bearing contact. Const, holds no
//                          changing data: the state, and which bearing reached the air gap when
//                          derivatives() refuses a state, live in the integrator.
//
// The amplifiers are linear and driven only by the held command, so their 16 states are advanced
// exactly across each sample (ZOH) by the backend, and CVODE integrates the other 76 states (rotor 20,
// sensors 32, filters 24) with the coil currents as a known smooth function of time inside the sample:
// i(t) = C_a x_a(t) with x_a(t) = x_ss + V e^(Lambda (t - t_k)) V^-1 (x_a(t_k) - x_ss). A jump of the
// command then reaches the rotor only through the fourth derivative of the current, so the BDF history
// stays valid across sample instants (with the command in CVODE's right-hand side every sample instant
// is a kink that costs ~16 steps and several Jacobian factorisations per sample). The held input of
// the ContinuousModel is therefore [command V (4), modal coefficients of the amplifier transients at t_k
// (4 channels x 4 modes, complex: 32), t_k (1), the drive state (4)], filled once per sample by make_held_input().
// The backend that steps it (CVODE, or the exact ZOH discretisation) is core/backend/rotor_backend.hpp.
//
// Channels (sensor and command): NDEX, NDEY, DEX, DEY; sensor in V (8 mV/um through the electronics),
// commands in V to the amplifiers.
#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "core/plant/continuous_model.hpp"
#include "core/plant/plant.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"

namespace amb::rotor {

/// Instantaneous AMB and contact quantities at a state (for truth and tests).
struct RotorForces {
  Eigen::Vector4d bearing_displacement_m;  ///< NDEX, NDEY, DEX, DEY
  Eigen::Vector4d current_A;               ///< perturbation currents i
  Eigen::Vector4d amb_force_N;
  Eigen::Vector4d contact_force_N;
  bool contact[2] = {false, false};  ///< NDE, DE touchdown bearing
};

class RotorContinuousModel final : public plant::ContinuousModel {
 public:
  /// Keeps `models` by reference (it must outlive this model) and a copy of `scenario`. Throws
  /// amb::ConfigError if the scenario refers to planes or exciters the rig does not have.
  RotorContinuousModel(const RotorModels& models, const RotorScenario& scenario);

  /// The held input: [command V (4), amplifier transient coefficients (32), t_k, then plant::DriveState:
  /// spin-down start s, spin-down rate rad/s^2, amplifiers-off time s, amplifiers-off ramp s].
  static constexpr int kTk = 36, kSpinDownT0 = 37, kSpinDownRate = 38, kAmpsOffT0 = 39, kAmpsOffRamp = 40;
  static constexpr int kInputSize = 41;
  /// 76: [x_m (20), x_s (32), x_f (24)] of (3.10), the amplifier states x_a excluded (see above).
  int state_size() const override { return n_; }
  int input_size() const override { return kInputSize; }
  void initial_state(Eigen::Ref<Eigen::VectorXd> x0) const override;
  /// Real-time safe.
  bool derivatives(double t, const double* x, const double* u, double* xdot) const noexcept override;
  /// With the nonlinear force law (3.3), singular at the air gap, a state that puts a bearing displacement
  /// at or beyond 0.98 of its gap is refused: `why` = {the channel (NDEX, NDEY, DEX, DEY: 0..3), its
  /// displacement (m), the gap (m)}. Real-time safe.
  bool derivatives_or_violation(double t, const double* x, const double* u, double* xdot,
                                plant::DomainViolation& why) const noexcept override;
  int root_count() const override { return touchdown_ ? 2 : 0; }
  /// r_b^2 - Cmin^2 at the NDE and DE touchdown bearings. Real-time safe.
  void roots(double t, const double* x, double* g) const noexcept override;
  /// Analytic df/dx (contact: normal stiffness only). Real-time safe.
  bool jacobian(double t, const double* x, const double* u, double* J) const noexcept override;
  bool has_jacobian() const override { return true; }
  /// df/dx's structure: A_base_'s nonzeros (the electronics' chains, block lower triangular below the
  /// rotor), the full modal block and the diagonal: 700 of the 76 x 76 entries on the reference rig
  /// (tests/backend/klu_solver_test.cpp prints the count).
  bool jacobian_pattern(std::vector<int>& col_ptr, std::vector<int>& row_index) const override;
  /// The same df/dx as jacobian(), in the pattern's order. Real-time safe.
  bool jacobian_sparse(double t, const double* x, const double* u, double* values) const noexcept override;
  bool is_linear() const override;

  /// AMB and contact forces at (t, x) with the held input u (kInputSize). Real-time safe.
  void forces(double t, const double* x, const double* u, RotorForces& out) const noexcept;
  /// The held input for a sample starting at t_k with command u (4) and amplifier states x_a (16):
  /// a_ck = (C V)_k (V^-1 (x_a,c - x_ss u_c))_k, so that i_c(t) = (C x_ss) u_c + Re sum_k a_ck e^(l_k (t -
  /// t_k)). Real-time safe.
  /// `drive`: what the rig asked of the drive and the amplifiers (plant::DriveState{}: nothing).
  void make_held_input(const double* u, const double* x_a, double t_k, const plant::DriveState& drive,
                       double* hold) const noexcept;
  /// Writes the drive's state into a held input. Real-time safe.
  static void hold_drive(const plant::DriveState& d, double* hold) noexcept;
  /// Speed and angle at t under the held input's drive state. Real-time safe.
  double speed_rad_s(double t, const double* u) const noexcept;
  double angle_rad(double t, const double* u) const noexcept;
  /// 1 while the amplifiers are on, falling linearly to 0 over the off ramp. Real-time safe.
  static double amplifier_gain(double t, const double* u) noexcept;
  /// The force (x, y, N) of scenario().unbalance[plane] at t under the held input's drive. Real-time safe.
  void unbalance_force(std::size_t plane, double t, const double* u, double* f_N) const noexcept;
  /// Coil perturbation currents at time t from the held input (exact amplifier response). Real-time safe.
  void currents(double t, const double* u, double* i_A) const noexcept;
  /// Exact ZOH step of one amplifier over a sample: x_a <- Phi x_a + Gamma u (4 x 4, 4 x 1).
  const Eigen::Matrix4d& amplifier_phi() const { return amp_phi_; }
  const Eigen::Vector4d& amplifier_gamma() const { return amp_gamma_; }
  /// Sensor voltages y = C x. Real-time safe.
  void sensor_output(const double* x, double* y_V) const noexcept;
  /// Displacement at the sensor planes (m). Real-time safe.
  void sensor_displacement(const double* x, double* d_m) const noexcept;

  const RotorModels& models() const { return models_; }
  const RotorScenario& scenario() const { return scenario_; }
  /// nm x 2P: the modal input of the unbalance forces (x, y per scenario().unbalance plane).
  const Eigen::MatrixXd& unbalance_input() const { return B_unb_; }
  /// nm: the modal gravity force (RotorModels::gravity_modal at the scenario's gravity).
  const Eigen::VectorXd& gravity_force() const { return g_modal_; }
  /// The full 92-state vector of (3.10) from the CVODE state and the amplifier states.
  void full_state(const double* x, const double* x_a, double* x92) const noexcept;
  /// Per-state absolute tolerances for CVODE scaled from `displacement_m`.
  Eigen::VectorXd absolute_tolerances(double displacement_m) const;
  /// The linear model at speed `speed_rad_s` with inputs [u (4); gravity (1)] (for the exact path).
  numerics::StateSpace linear_model_with_gravity(double speed_rad_s) const;

 private:
  double amb_force(int c, double x_m, double i_A, double* dfdx, double* dfdi) const noexcept;
  /// The modal block of df/dx (nm x nm, on the stack: 20 modes per plane at most).
  using ModalBlock = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 4 * 20, 4 * 20>;
  void modal_jacobian(double t, const double* x, const double* u, ModalBlock& Jm) const noexcept;
  void build_sparse_pattern();

  const RotorModels& models_;
  RotorScenario scenario_;
  int n_ = 0, nm_ = 0, xa0_ = 0, na_ = 4;
  bool touchdown_ = true;
  Eigen::MatrixXd A_base_;  ///< (3.10) at standstill without AMB forces, amplifier rows/cols removed
  Eigen::MatrixXd C_y_;     ///< 4 x n
  Eigen::Matrix4cd amp_V_, amp_Vinv_;     ///< eigenvectors of one amplifier's A
  Eigen::Vector4cd amp_lambda_, amp_CV_;  ///< eigenvalues, C V
  Eigen::Vector4d amp_xss_;               ///< steady state per volt: -A^-1 B
  Eigen::Matrix4d amp_phi_;
  Eigen::Vector4d amp_gamma_;
  Eigen::MatrixXd C_b_;      ///< 4 x nm: bearing-plane displacement
  Eigen::MatrixXd C_s_;      ///< 4 x nm: sensor-plane displacement
  Eigen::MatrixXd B_b_;      ///< nm x 4
  Eigen::MatrixXd B_unb_;    ///< nm x 2P
  Eigen::MatrixXd B_exc_;    ///< nm x (number of exciter forces)
  Eigen::VectorXd g_modal_;  ///< nm
  double kappa_[4] = {}, gap_[4] = {}, bias_[4] = {};
  double current_limit_A_ = 10.0;
  // The sparse Jacobian (CSC): pattern, A_base_ at its entries, and where each modal (i, j) is stored.
  std::vector<int> col_ptr_, row_index_, modal_index_;
  std::vector<double> base_values_;
};

}  // namespace amb::rotor
