#pragma once
// What every process needs to know about a rig without simulating it: channel names, command and sensor
// limits, clearance, maximum speed, sample rate. Read from the rig file by pure functions, once, when an
// experiment loads; the simulated backends describe themselves with the same functions, so the description
// and the plant cannot disagree.
#include <toml++/toml.h>

#include <string>
#include <vector>

namespace amb::rotor {
struct RotorRigConfig;
}

namespace amb::plant {

struct BeamParameters;

/// Static description of a rig.
struct PlantInfo {
  std::string rig;  // "beam" or "rotor"
  double sample_time_s = 0.0;
  std::vector<std::string> sensor_channels;  // e.g. {"THETA"} or {"NDEX","NDEY","DEX","DEY"}
  std::vector<std::string> command_channels;
  std::vector<std::string> coil_names;   // entries of Truth::current_A
  std::vector<std::string> force_names;  // entries of Truth::force_N
  double command_limit_V = 0.0;          // amplifier input range: |u| <= limit
  double sensor_limit_V = 0.0;           // ADC range: a reading beyond it is not trusted by a controller
  double clearance_m = 0.0;              // Cmin of ISO 14839-2 (beam: rail angle in rad)
  double max_speed_rad_s = 0.0;          // the rig file's max_speed_rpm: the rotor's drive, the beam's motor
  std::string displacement_unit = "m";   // "m" for the rotor, "rad" for the beam
  double sensor_gain_V_per_unit = 1.0;   // sensor volts per displacement_unit
};

PlantInfo describe_beam(const BeamParameters& p);
PlantInfo describe_rotor(const rotor::RotorRigConfig& rig);

/// The description of rig `rig` ("beam" | "rotor") from its parsed rig file. Throws ConfigError naming the
/// key and the value (prefixed by `file_label`) when the file is not a valid rig file of that kind.
PlantInfo describe_rig(const std::string& rig, const toml::table& rig_table, const std::string& file_label);

}  // namespace amb::plant
