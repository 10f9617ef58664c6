#include "core/rig/beam_rig.hpp"

#include "core/util/error.hpp"

namespace amb::plant {

namespace {
constexpr double kGravity_m_s2 = 9.80665;
}

double BeamParameters::motor_mass_torque_N_m() const { return motor_mass_kg * kGravity_m_s2 * motor_arm_m; }

double BeamParameters::magnet_torque_capacity_N_m() const {
  return 4.0 * torque_constant * bias_current_A * transconductance_A_per_V * command_limit_V;
}

double BeamParameters::max_unbalance_torque_N_m() const {
  const double w = motor_max_speed_rpm * kRpmToRadS;
  return unbalance_mass_kg * unbalance_radius_m * w * w * unbalance_arm_m;
}

namespace {
BeamParameters parse_beam_parameters_unlabelled(const toml::table& rig) {
  using namespace amb::config;
  TableReader root(&rig, "");
  BeamParameters p;
  {
    TableReader r(root.table("beam"), root.key_path("beam"));
    p.beam_inertia_kg_m2 = r.number("inertia_kg_m2", std::nullopt, positive());
    p.damping_N_m_s = r.number("damping_N_m_s_per_rad", 0.0, non_negative());
    p.rail_angle_rad = r.number("rail_angle_rad", 0.013, positive());
    r.finish();
  }
  {
    TableReader r(root.table("magnets"), root.key_path("magnets"));
    p.gap_angle_rad = r.number("gap_angle_rad", std::nullopt, positive());
    p.torque_constant = r.number("torque_constant_N_m_per_A2", std::nullopt, positive());
    p.bias_current_A = r.number("bias_current_A", std::nullopt, positive());
    p.inductance_H = r.number("inductance_H", std::nullopt, positive());
    p.resistance_ohm = r.number("resistance_ohm", std::nullopt, non_negative());
    r.finish();
    if (p.gap_angle_rad <= p.rail_angle_rad) {
      r.fail("gap_angle_rad", format_number(p.gap_angle_rad),
             "must exceed beam.rail_angle_rad = " + format_number(p.rail_angle_rad) +
                 " (the magnetic gap must stay open when the beam rests on a rail)");
    }
  }
  {
    TableReader r(root.table("amplifier"), root.key_path("amplifier"));
    p.transconductance_A_per_V = r.number("transconductance_A_per_V", std::nullopt, positive());
    p.command_limit_V = r.number("command_limit_V", std::nullopt, positive());
    p.current_loop_gain_V_per_A = r.number("loop_gain_V_per_A", std::nullopt, positive());
    p.supply_V = r.number("supply_V", std::nullopt, positive());
    r.finish();
  }
  {
    TableReader r(root.table("sensor"), root.key_path("sensor"));
    p.sensor_gain_V_per_rad = r.number("gain_V_per_rad", std::nullopt, positive());
    p.sensor_range_V = r.number("range_V", 10.0, positive());
    p.sensor_noise_std_V =
        r.number("noise_std_V", 0.0, in_range(0.0, p.sensor_range_V, false, false, "sensor.range_V"));
    r.finish();
  }
  {
    TableReader r(root.table("motor"), root.key_path("motor"));
    p.motor_mass_kg = r.number("mass_kg", 0.0, non_negative());
    p.motor_arm_m = r.number("arm_m", 0.0, non_negative());
    p.unbalance_mass_kg = r.number("unbalance_mass_kg", 0.0, non_negative());
    p.unbalance_radius_m = r.number("unbalance_radius_m", 0.0, non_negative());
    p.unbalance_arm_m = r.number("unbalance_arm_m", 0.0, non_negative());
    p.motor_max_speed_rpm = r.number("max_speed_rpm", std::nullopt, positive());
    r.finish();
  }
  {
    TableReader r(root.table("contact"), root.key_path("contact"));
    p.contact_stiffness = r.number("stiffness_N_m_per_rad", std::nullopt, positive());
    p.contact_damping = r.number("damping_N_m_s_per_rad", 0.0, non_negative());
    r.finish();
  }
  {
    TableReader r(root.table("sampling"), root.key_path("sampling"));
    p.sample_rate_hz = r.number("sample_rate_hz", std::nullopt, positive());
    r.finish();
  }
  root.table("fallback");  // the rig's fallback controller: rig/fallback_gains.hpp
  root.table("landing");   // the rest position of a landing: experiment/safety_settings.hpp
  root.finish();
  // The magnets must be able to hold the motor's weight and its unbalance at full speed, or no controller
  // could keep the beam off the rails at the speeds the rig file allows.
  if (p.motor_mass_torque_N_m() + p.max_unbalance_torque_N_m() > p.magnet_torque_capacity_N_m()) {
    TableReader(nullptr, "motor")
        .fail("max_speed_rpm", format_number(p.motor_max_speed_rpm),
              "the unbalance torque there (" + format_number(p.max_unbalance_torque_N_m()) +
                  " N m) and the motor's weight (" + format_number(p.motor_mass_torque_N_m()) +
                  " N m) exceed what the magnets give at the full command (" +
                  format_number(p.magnet_torque_capacity_N_m()) + " N m)");
  }
  return p;
}
}  // namespace

BeamParameters parse_beam_parameters(const toml::table& rig, const std::string& file_label) {
  try {
    return parse_beam_parameters_unlabelled(rig);
  } catch (const ConfigError& e) {
    if (file_label.empty()) throw;
    throw ConfigError(file_label + ": " + e.what());
  }
}

BeamScenario parse_beam_scenario(config::TableReader& plant, const BeamParameters& rig,
                                 const std::string& base_dir) {
  BeamScenario s;
  config::TableReader speed(plant.table("speed"), plant.key_path("speed"));
  s.speed = SpeedProfile::from_config(speed, base_dir, rig.motor_max_speed_rpm);
  speed.finish();
  plant.put_table("speed", speed.resolved());
  s.initial_angle_rad =
      plant.number("initial_angle_rad", 0.0,
                   config::in_range(-rig.rail_angle_rad, rig.rail_angle_rad, false, false,
                                    "within the rails, the rig file's beam.rail_angle_rad"));
  // Noise wider than the ADC range would be no reading at all.
  s.sensor_noise_std_V =
      plant.number("sensor_noise_std_V", rig.sensor_noise_std_V,
                   config::in_range(0.0, rig.sensor_range_V, false, false, "the rig file's sensor.range_V"));
  s.noise_seed = static_cast<std::uint64_t>(plant.integer("noise_seed", 1, config::non_negative()));
  return s;
}

}  // namespace amb::plant
