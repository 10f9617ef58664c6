#include "core/rig/rig_description.hpp"

#include "core/rig/beam_rig.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/util/error.hpp"

namespace amb::plant {

PlantInfo describe_beam(const BeamParameters& p) {
  PlantInfo info;
  info.rig = "beam";
  info.sample_time_s = 1.0 / p.sample_rate_hz;
  info.sensor_channels = {"THETA"};
  info.command_channels = {"THETA"};
  info.coil_names = {"I1", "I2"};
  info.force_names = {"TORQUE"};
  info.command_limit_V = p.command_limit_V;
  info.sensor_limit_V = p.sensor_range_V;
  info.clearance_m = p.rail_angle_rad;
  info.max_speed_rad_s = p.motor_max_speed_rpm * kRpmToRadS;
  info.displacement_unit = "rad";
  info.sensor_gain_V_per_unit = p.sensor_gain_V_per_rad;
  return info;
}

PlantInfo describe_rotor(const rotor::RotorRigConfig& rig) {
  PlantInfo info;
  info.rig = "rotor";
  info.sample_time_s = 1.0 / rig.sample_rate_hz;
  info.sensor_channels.assign(rotor::kRotorChannels.begin(), rotor::kRotorChannels.end());
  info.command_channels = info.sensor_channels;
  info.coil_names = info.sensor_channels;
  info.force_names = info.sensor_channels;
  info.command_limit_V = rig.amplifier.command_limit_V;
  info.sensor_limit_V = rig.sensor.range_V;
  info.clearance_m = rig.touchdown.clearance_m;
  info.max_speed_rad_s = rig.max_speed_rpm * kRpmToRadS;
  info.displacement_unit = "m";
  info.sensor_gain_V_per_unit = rig.sensor.gain_V_m;
  return info;
}

PlantInfo describe_rig(const std::string& rig, const toml::table& rig_table, const std::string& file_label) {
  if (rig == "beam") return describe_beam(parse_beam_parameters(rig_table, file_label));
  if (rig == "rotor") return describe_rotor(rotor::parse_rotor_rig(rig_table));
  throw ConfigError("rig = \"" + rig + "\": must be \"beam\" or \"rotor\"");
}

}  // namespace amb::plant
