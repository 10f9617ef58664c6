#include "core/plant/beam_model.hpp"

#include <algorithm>
#include <cmath>

namespace amb::plant {

BeamModel::BeamModel(BeamParameters params, SpeedProfile speed, double initial_angle_rad)
    : p_(params), speed_(std::move(speed)), theta0_(initial_angle_rad) {}

void BeamModel::initial_state(Eigen::Ref<Eigen::VectorXd> x0) const {
  x0.setZero();
  x0[0] = theta0_;
  x0[2] = p_.bias_current_A;
  x0[3] = p_.bias_current_A;
}

double BeamModel::magnetic_torque(double theta, double i1, double i2) const noexcept {
  const double g0 = p_.gap_angle_rad;
  const double a = g0 * i1 / (g0 + theta);
  const double b = g0 * i2 / (g0 - theta);
  return p_.torque_constant * (b * b - a * a);
}

double BeamModel::contact_torque(double theta, double theta_dot) const noexcept {
  const double r = p_.rail_angle_rad;
  double pen = 0.0;
  if (theta > r) pen = theta - r;
  if (theta < -r) pen = theta + r;
  if (pen == 0.0) return 0.0;
  // Spring and damper, one-sided: the rail pushes but never pulls.
  const double t = -p_.contact_stiffness * pen - p_.contact_damping * theta_dot;
  return pen > 0.0 ? std::min(t, 0.0) : std::max(t, 0.0);
}

double BeamModel::unbalance_torque(double t, double t0, double rate) const noexcept {
  const double w = speed_.speed_rad_s(t, t0, rate);
  return p_.unbalance_mass_kg * w * w * p_.unbalance_radius_m * p_.unbalance_arm_m *
         std::sin(speed_.angle_rad(t, t0, rate));
}

double BeamModel::acceleration(double t, double theta, double theta_dot, double i1, double i2, double t0,
                               double rate) const noexcept {
  const double torque = -p_.damping_N_m_s * theta_dot + magnetic_torque(theta, i1, i2) +
                        p_.motor_mass_torque_N_m() + unbalance_torque(t, t0, rate) +
                        contact_torque(theta, theta_dot);
  return torque / p_.total_inertia();
}

bool BeamModel::derivatives(double t, const double* x, const double* u, double* xdot) const noexcept {
  const double theta = x[0], theta_dot = x[1], i1 = x[2], i2 = x[3];
  const double g0 = p_.gap_angle_rad;
  // The gap closes only beyond the rail; a state there is outside the model (CVODE retries).
  if (!(std::abs(theta) < g0) || !std::isfinite(theta_dot)) return false;
  const double cmd = std::clamp(u[0], -p_.command_limit_V, p_.command_limit_V);
  const double i_pert = p_.transconductance_A_per_V * cmd;
  const double ref1 = p_.bias_current_A + i_pert;
  const double ref2 = p_.bias_current_A - i_pert;
  // Amplifiers off: no voltage across the coils, whose currents decay through their resistance.
  const bool on = t < u[3];
  const double v1 = on ? std::clamp(p_.current_loop_gain_V_per_A * (ref1 - i1), -p_.supply_V, p_.supply_V) : 0.0;
  const double v2 = on ? std::clamp(p_.current_loop_gain_V_per_A * (ref2 - i2), -p_.supply_V, p_.supply_V) : 0.0;
  const double l1 = p_.inductance_H * g0 / (g0 + theta);
  const double l2 = p_.inductance_H * g0 / (g0 - theta);
  const double dl1 = -p_.inductance_H * g0 * theta_dot / ((g0 + theta) * (g0 + theta));
  const double dl2 = p_.inductance_H * g0 * theta_dot / ((g0 - theta) * (g0 - theta));
  xdot[0] = theta_dot;
  xdot[1] = acceleration(t, theta, theta_dot, i1, i2, u[1], u[2]);
  xdot[2] = (v1 - i1 * dl1 - p_.resistance_ohm * i1) / l1;
  xdot[3] = (v2 - i2 * dl2 - p_.resistance_ohm * i2) / l2;
  return true;
}

bool BeamModel::jacobian(double t, const double* x, const double* u, double* J) const noexcept {
  const double theta = x[0], theta_dot = x[1], i1 = x[2], i2 = x[3];
  const double g0 = p_.gap_angle_rad, L0 = p_.inductance_H, R = p_.resistance_ohm,
               K = p_.current_loop_gain_V_per_A;
  if (!(std::abs(theta) < g0) || !std::isfinite(theta_dot)) return false;
  const double cmd = std::clamp(u[0], -p_.command_limit_V, p_.command_limit_V);
  const double i_pert = p_.transconductance_A_per_V * cmd;
  const double e1 = K * (p_.bias_current_A + i_pert - i1), e2 = K * (p_.bias_current_A - i_pert - i2);
  const bool on = t < u[3];
  const double v1 = on ? std::clamp(e1, -p_.supply_V, p_.supply_V) : 0.0;
  const double v2 = on ? std::clamp(e2, -p_.supply_V, p_.supply_V) : 0.0;
  const double dv1 = on && std::abs(e1) < p_.supply_V ? -K : 0.0;  // d v1 / d I1 (0 while clipped or off)
  const double dv2 = on && std::abs(e2) < p_.supply_V ? -K : 0.0;
  const double gp = g0 + theta, gm = g0 - theta, Jb = p_.total_inertia(), ct = p_.torque_constant;
  for (int i = 0; i < 16; ++i) J[i] = 0.0;
  auto at = [J](int row, int col) -> double& { return J[col * 4 + row]; };
  at(0, 1) = 1.0;
  // (6.4) with (6.6): d(T2 - T1) and the active side of the rail contact.
  double dc_dtheta = 0.0, dc_drate = 0.0;
  const double r = p_.rail_angle_rad;
  const double pen = theta > r ? theta - r : (theta < -r ? theta + r : 0.0);
  if (pen != 0.0) {
    const double t = -p_.contact_stiffness * pen - p_.contact_damping * theta_dot;
    if ((pen > 0.0 && t < 0.0) || (pen < 0.0 && t > 0.0)) {
      dc_dtheta = -p_.contact_stiffness;
      dc_drate = -p_.contact_damping;
    }
  }
  const double g2 = g0 * g0;
  at(1, 0) = (2.0 * ct * g2 * (i2 * i2 / (gm * gm * gm) + i1 * i1 / (gp * gp * gp)) + dc_dtheta) / Jb;
  at(1, 1) = (-p_.damping_N_m_s + dc_drate) / Jb;
  at(1, 2) = -2.0 * ct * g2 * i1 / (gp * gp) / Jb;
  at(1, 3) = 2.0 * ct * g2 * i2 / (gm * gm) / Jb;
  // (6.5) rewritten: dI1/dt = (g0 + theta) / (L0 g0) (v1 - R I1) + I1 theta_dot / (g0 + theta), and
  // dI2/dt = (g0 - theta) / (L0 g0) (v2 - R I2) - I2 theta_dot / (g0 - theta).
  at(2, 0) = (v1 - R * i1) / (L0 * g0) - i1 * theta_dot / (gp * gp);
  at(2, 1) = i1 / gp;
  at(2, 2) = gp / (L0 * g0) * (dv1 - R) + theta_dot / gp;
  at(3, 0) = -(v2 - R * i2) / (L0 * g0) - i2 * theta_dot / (gm * gm);
  at(3, 1) = -i2 / gm;
  at(3, 3) = gm / (L0 * g0) * (dv2 - R) - theta_dot / gm;
  return true;
}

void BeamModel::roots(double /*t*/, const double* x, double* g) const noexcept {
  g[0] = x[0] - p_.rail_angle_rad;
  g[1] = x[0] + p_.rail_angle_rad;
}

BeamLinearModel BeamModel::linearized() const {
  const double J = p_.total_inertia();
  const double ct = p_.torque_constant, ib = p_.bias_current_A, g0 = p_.gap_angle_rad;
  BeamLinearModel m;
  m.A << 0.0, 1.0, 4.0 * ct * ib * ib / (J * g0), -p_.damping_N_m_s / J;
  m.B << 0.0, -4.0 * ct * ib / J;
  m.P << 0.0, 0.0, 1.0 / J, 0.0;
  m.C << 1.0, 0.0;
  return m;
}

}  // namespace amb::plant
