#pragma once
// The balancing beam of dissertation section 6.2 as a ContinuousModel.
//
// State x = [theta (rad), theta_dot (rad/s), I1 (A), I2 (A)], input u = [command voltage (V)].
//
//   J_b theta_dd = -D_b theta_d + T2 - T1 + T_m + T_d(t) + T_contact                     (6.4)
//   L1 dI1/dt = v1 - I1 dL1/dt - R I1,   L1 = L0 g0 / (g0 + theta)                        (6.5a)
//   L2 dI2/dt = v2 - I2 dL2/dt - R I2,   L2 = L0 g0 / (g0 - theta)                        (6.5b)
//   T1 = c_t (g0 I1 / (g0 + theta))^2,   T2 = c_t (g0 I2 / (g0 - theta))^2                (6.6)
//   T_d = m_d w^2 r_d l_d sin(phi(t)),   T_m = m_m g l_m,   J_b = J_beam + m_m l_m^2      (6.7)
//
// The current-mode amplifier sets the references I1* = I_b + k_a u, I2* = I_b - k_a u and drives each
// coil with v = K (I* - I), clipped to the supply. The rails at +-rail_angle are a stiff one-sided
// contact (spring and damper acting only while the beam presses on a rail), with root functions so
// that CVODE stops and restarts at each impact.
//
// linearized() returns (6.8): x = [theta, theta_dot], input the perturbation current I (A).
#include <Eigen/Dense>
#include <array>
#include <limits>

#include "core/plant/continuous_model.hpp"
#include "core/rig/beam_rig.hpp"
#include "core/rig/speed_profile.hpp"

namespace amb::plant {

/// (6.8) for the beam: A (2x2), B (2x1), P (2x2), C (1x2).
struct BeamLinearModel {
  Eigen::Matrix2d A;
  Eigen::Vector2d B;
  Eigen::Matrix2d P;
  Eigen::RowVector2d C;
};

class BeamModel final : public ContinuousModel {
 public:
  static constexpr double kNever = std::numeric_limits<double>::infinity();
  /// `initial_angle_rad` is theta at t = 0 (initial_state()); the rate is 0 and both coils carry I_b.
  BeamModel(BeamParameters params, SpeedProfile speed, double initial_angle_rad = 0.0);

  int state_size() const override { return 4; }
  /// [command V, spin-down start s, spin-down rate rad/s^2, amplifiers-off time s] (plant::DriveState;
  /// +Inf times: neither).
  static constexpr int kInputSize = 4;
  /// The held input of command `command_V` with the drive as its profile has it and the amplifiers on.
  static std::array<double, kInputSize> held_input(double command_V) noexcept {
    return {command_V, kNever, 0.0, kNever};
  }
  int input_size() const override { return kInputSize; }
  void initial_state(Eigen::Ref<Eigen::VectorXd> x0) const override;
  bool derivatives(double t, const double* x, const double* u, double* xdot) const noexcept override;
  int root_count() const override { return 2; }
  void roots(double t, const double* x, double* g) const noexcept override;
  /// Analytic df/dx (column-major 4x4). Supplied so that CVODE does not fall back to its difference-
  /// quotient Jacobian, which allocates a vector wrapper on every evaluation. Real-time safe.
  bool jacobian(double t, const double* x, const double* u, double* J) const noexcept override;
  bool has_jacobian() const override { return true; }

  /// Net magnetic torque T2 - T1 (6.6). Real-time safe.
  double magnetic_torque(double theta, double i1, double i2) const noexcept;
  /// Rail contact torque (zero off the rails). Real-time safe.
  double contact_torque(double theta, double theta_dot) const noexcept;
  /// Unbalance torque T_d(t), with the drive braking from `spin_down_t0_s` on. Real-time safe.
  double unbalance_torque(double t, double spin_down_t0_s = kNever, double rate_rad_s2 = 0.0) const noexcept;
  /// Angular acceleration for given angle, rate, coil currents and time. Real-time safe.
  double acceleration(double t, double theta, double theta_dot, double i1, double i2,
                      double spin_down_t0_s = kNever, double rate_rad_s2 = 0.0) const noexcept;

  BeamLinearModel linearized() const;
  const BeamParameters& parameters() const { return p_; }
  const SpeedProfile& speed() const { return speed_; }

 private:
  BeamParameters p_;
  SpeedProfile speed_;
  double theta0_;
};

}  // namespace amb::plant
