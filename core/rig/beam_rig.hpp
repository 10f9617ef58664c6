#pragma once
// The balancing-beam rig file (configs/rigs/beam.toml) and an experiment's beam scenario (its [plant]
// table), read strictly: pure parsing, no model and no solver, so that every process can read them.
#include <toml++/toml.h>

#include <cstdint>
#include <string>

#include "core/config/toml_reader.hpp"
#include "core/rig/speed_profile.hpp"

namespace amb::plant {

struct BeamParameters {
  double beam_inertia_kg_m2 = 0.0;  // without the motor
  double damping_N_m_s = 0.0;       // D_b
  double rail_angle_rad = 0.0;
  double gap_angle_rad = 0.0;    // g0
  double torque_constant = 0.0;  // c_t, N m / A^2
  double bias_current_A = 0.0;
  double inductance_H = 0.0;  // L0
  double resistance_ohm = 0.0;
  double transconductance_A_per_V = 0.0;
  double command_limit_V = 0.0;
  double current_loop_gain_V_per_A = 0.0;
  double supply_V = 0.0;
  double sensor_gain_V_per_rad = 0.0;
  double sensor_noise_std_V = 0.0;
  double sensor_range_V = 10.0;  // ADC range: |y| beyond it clips and is flagged
  double motor_mass_kg = 0.0;
  double motor_arm_m = 0.0;
  double unbalance_mass_kg = 0.0;
  double unbalance_radius_m = 0.0;
  double unbalance_arm_m = 0.0;
  double motor_max_speed_rpm = 0.0;  // the motor's maximum; bounds every speed of a run
  double contact_stiffness = 0.0;    // N m / rad
  double contact_damping = 0.0;      // N m s / rad
  double sample_rate_hz = 0.0;

  /// J_b of (6.4): beam plus motor.
  double total_inertia() const { return beam_inertia_kg_m2 + motor_mass_kg * motor_arm_m * motor_arm_m; }
  /// T_m of (6.7).
  double motor_mass_torque_N_m() const;
  /// The largest magnetic torque at theta = 0, the full command on both coils: c_t [(I_b + i)^2 - (I_b -
  /// i)^2] = 4 c_t I_b i with i = k_a u_max (6.5).
  double magnet_torque_capacity_N_m() const;
  /// The amplitude of the unbalance torque m_d r_d w^2 l_d at the motor's max_speed_rpm (6.7).
  double max_unbalance_torque_N_m() const;
};

/// Reads configs/rigs/beam.toml (strict: unknown keys are errors). Throws ConfigError naming the key.
BeamParameters parse_beam_parameters(const toml::table& rig, const std::string& file_label);

/// What an experiment sets on top of the rig description (table [plant] of the experiment file).
struct BeamScenario {
  SpeedProfile speed;              // motor speed (table [plant.speed])
  double initial_angle_rad = 0.0;  // start angle (on a rail: -beam.rail_angle_rad)
  double sensor_noise_std_V = -1;  // < 0: the rig file's value
  std::uint64_t noise_seed = 1;
};

/// Reads the scenario for the rig `rig`; ranges from its file: [plant.speed] speeds within
/// [0, motor.max_speed_rpm], initial_angle_rad within the rails [-beam.rail_angle_rad, rail_angle_rad],
/// sensor_noise_std_V in [0, sensor.range_V] (default: the rig file's noise_std_V), noise_seed >= 0.
/// Throws ConfigError naming the key and the value.
BeamScenario parse_beam_scenario(config::TableReader& plant, const BeamParameters& rig,
                                 const std::string& base_dir);

}  // namespace amb::plant
