#pragma once
// The linear models of the rotor AMB system (dissertation sec. 3.2), built from the rig file:
//
//   modal rotor (3.2)       20 states  [eta_x, eta_x', eta_y, eta_y'] (5 modes per plane: 2 rigid, 3 bending)
//   rotor + AMBs (3.5)      20 states  input: perturbation currents i (A), output: sensor-plane displacement
//   (m) full model (3.10)       92 states  [x_m (20), x_s (32), x_a (16), x_f (24)], input: control V,
//   output: V gain + delay (3.11)     16 states  input: sensor-plane displacement (m), output: V design model
//   (3.12)     36 states  [x_m (20), x_d (16)], input: control V, output: V
//
// Channels are always in the order NDEX, NDEY, DEX, DEY (docs/architecture.md section 8). The AMB force per axis is
// f = k_x x + k_i i (3.4b) with k_x > 0 the negative stiffness, so A_m^ = A_m + B_m K_x C_b (3.5) has
// unstable poles (the open loop is unstable).
#include <Eigen/Dense>
#include <array>
#include <complex>
#include <string>
#include <vector>

#include "core/numerics/state_space.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_fe.hpp"

namespace amb::rotor {

inline constexpr int kRotorModalStates = 20;

struct RotorModels {
  RotorRigConfig rig;
  RotorFe fe;
  PlaneModes modes;  ///< free-free plane modes kept (mass-normalised), 2N x m
  int modes_kept = 5;
  int nde_node = 0, de_node = 0, nde_sensor_node = 0, de_sensor_node = 0;
  // Modal rotor, m modes per plane, state [eta_x (m), eta_x' (m), eta_y (m), eta_y' (m)]:
  //   x_m' = (A_m0 + Omega G_m) x_m + B_f F,   with F the forces on the channels below.
  Eigen::MatrixXd A_m0;       ///< 4m x 4m, at standstill, no AMB stiffness
  Eigen::MatrixXd G_m;        ///< 4m x 4m, gyroscopic part per rad/s
  Eigen::MatrixXd B_bearing;  ///< 4m x 4: forces at NDEX, NDEY, DEX, DEY (N)
  Eigen::MatrixXd C_bearing;  ///< 4 x 4m: displacement at the bearing planes (m)
  Eigen::MatrixXd C_sensor;   ///< 4 x 4m: displacement at the sensor planes (m)
  Eigen::MatrixXd B_exciter;  ///< 4m x 2E: forces at each exciter, x then y (MIDX, MIDY, QTRX, QTRY)
  std::vector<std::string> exciter_names;  ///< MIDX, MIDY, ...
  Eigen::VectorXd gravity_modal;  ///< 4m: modal force of 1 m/s^2 of gravity along -x and -y each / sqrt(2)
  Eigen::Vector4d k_x, k_i;       ///< per channel
  numerics::StateSpace amplifier, sensor, filter;  ///< SISO, one channel each
  double delay_s = 0.0;                            ///< computational delay
  double equivalent_delay_s = 0.0;                 ///< of the gain + delay model
  numerics::StateSpace gain_delay_channel;         ///< SISO, m -> V

  int modal_states() const { return 4 * modes_kept; }
  /// B_f restricted to one plane's force at a station (for unbalance / contact planes): 4m x 2 (x, y).
  Eigen::MatrixXd force_input_at(int node) const;
  /// Displacement (x, y) at a station: 2 x 4m.
  Eigen::MatrixXd displacement_output_at(int node) const;
};

/// Builds everything from the rig. Throws amb::ConfigError (bad rig) or std::runtime_error (numerics).
RotorModels build_rotor_models(const RotorRigConfig& rig);

/// Rotor + AMBs (3.5) at speed Omega: input i (A, 4), output sensor-plane displacement (m, 4).
numerics::StateSpace rotor_amb_model(const RotorModels& m, double speed_rad_s);

/// The full model (3.10) at speed Omega: 92 states, input control V, output sampled sensor V.
numerics::StateSpace full_model(const RotorModels& m, double speed_rad_s);
/// The disturbance input of the full model: 92 x (2 * exciters): exciter forces in N.
Eigen::MatrixXd full_disturbance_input(const RotorModels& m);

/// Gain + delay (3.11): 16 states, input sensor-plane displacement (m), output V.
numerics::StateSpace gain_delay_model(const RotorModels& m);

/// Design model (3.12) at speed Omega (0 for the TPF design): 36 states, input control V, output V.
numerics::StateSpace design_model(const RotorModels& m, double speed_rad_s = 0.0);

/// One lateral axis of the design model at standstill (dissertation 5.1.2: without gyroscopic coupling the x
/// and y planes decouple): the x-plane states of design_model(m, 0), 18 states [eta_x (5), eta_x' (5),
/// delay NDEX (4), delay DEX (4)], inputs and outputs NDEX, DEX. The y plane is identical.
numerics::StateSpace axis_design_model(const RotorModels& m);

/// SISO model of all the electronics of one channel with DC gain 1 (amplifier / dc gain, sensor / gain,
/// sampling filters, computational delay): what the gain + delay model replaces.
numerics::StateSpace electronics_chain(const RotorModels& m);

}  // namespace amb::rotor

namespace amb::rotor {

/// The unreduced FE rotor (400 states, [q; q']) on springs k at the NDE and DE bearings (both axes):
/// inputs: bearing forces (N, NDEX, NDEY, DEX, DEY), outputs: sensor-plane displacement in um (the scale
/// at which the dissertation quotes Hankel singular values). Stable for k > 0 (damping D > 0).
numerics::StateSpace supported_fe_model(const RotorModels& m, double support_stiffness_N_m);

/// Frequency response C (jwI - A)^-1 B(:, in) + D(out, in) of a MIMO model.
std::complex<double> frequency_response(const numerics::StateSpace& s, double w_rad_s, int out, int in);

}  // namespace amb::rotor
