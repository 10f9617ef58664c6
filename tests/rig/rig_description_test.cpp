// The rig description (core/rig/rig_description.hpp): read from the rig files without any model, equal to
// what the simulated backends describe themselves with, and bad files refused naming the key.
#include "core/rig/rig_description.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/config/toml_reader.hpp"
#include "core/rig/beam_rig.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rig/speed_profile.hpp"
#include "core/util/error.hpp"

namespace amb::plant {
namespace {

TEST(RigDescription, TheRotorFromItsRigFile) {
  const PlantInfo i = describe_rig("rotor", config::parse_file("configs/rigs/rotor.toml"), "rotor.toml");
  EXPECT_EQ(i.rig, "rotor");
  EXPECT_EQ(i.sensor_channels, (std::vector<std::string>{"NDEX", "NDEY", "DEX", "DEY"}));
  EXPECT_EQ(i.command_channels, i.sensor_channels);
  EXPECT_EQ(i.command_limit_V, 10.0);
  EXPECT_EQ(i.sensor_limit_V, 10.0);
  EXPECT_EQ(i.sensor_gain_V_per_unit, 8000.0);
  EXPECT_EQ(i.displacement_unit, "m");
  EXPECT_NEAR(i.sample_time_s, 1.0 / 12000.0, 1e-15);
  EXPECT_GT(i.clearance_m, 0.0);
}

TEST(RigDescription, TheBeamFromItsRigFile) {
  const PlantInfo i = describe_rig("beam", config::parse_file("configs/rigs/beam.toml"), "beam.toml");
  EXPECT_EQ(i.sensor_channels, std::vector<std::string>{"THETA"});
  EXPECT_EQ(i.command_limit_V, 2.0);
  EXPECT_EQ(i.sensor_limit_V, 10.0);
  EXPECT_EQ(i.displacement_unit, "rad");
  EXPECT_EQ(i.clearance_m, 0.013);
}

TEST(RigDescription, TheSensorRangeIsAKeyOfTheRigFile) {
  toml::table rig = config::parse_file("configs/rigs/beam.toml");
  rig["sensor"].as_table()->insert_or_assign("range_V", 5.0);
  EXPECT_EQ(describe_rig("beam", rig, "beam.toml").sensor_limit_V, 5.0);
  rig["sensor"].as_table()->insert_or_assign("range_V", -5.0);
  try {
    (void)describe_rig("beam", rig, "beam.toml");
    FAIL() << "a negative sensor range was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("range_V"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("-5"), std::string::npos) << e.what();
  }
}

TEST(RigDescription, TheMaximumSpeedClearanceAndCommandRangeAreKeysOfTheRigFile) {
  // The rotor's drive (18,000 rpm), the beam's motor (1,200 rpm).
  const PlantInfo r = describe_rig("rotor", config::parse_file("configs/rigs/rotor.toml"), "rotor.toml");
  EXPECT_NEAR(r.max_speed_rad_s, 18000.0 * 2.0 * M_PI / 60.0, 1e-9);
  EXPECT_EQ(r.clearance_m, 0.25e-3);
  const PlantInfo b = describe_rig("beam", config::parse_file("configs/rigs/beam.toml"), "beam.toml");
  EXPECT_NEAR(b.max_speed_rad_s, 1200.0 * 2.0 * M_PI / 60.0, 1e-9);

  toml::table rig = config::parse_file("configs/rigs/rotor.toml");
  rig.insert_or_assign("max_speed_rpm", 9000.0);
  EXPECT_NEAR(describe_rig("rotor", rig, "rotor.toml").max_speed_rad_s, 9000.0 * 2.0 * M_PI / 60.0, 1e-9);
  auto refused = [](const std::string& kind, const toml::table& t, const std::string& key) {
    try {
      (void)describe_rig(kind, t, kind + ".toml");
      ADD_FAILURE() << key << ": accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  rig.erase("max_speed_rpm");
  refused("rotor", rig, "max_speed_rpm: required key is missing");
  rig.insert_or_assign("max_speed_rpm", -1.0);
  refused("rotor", rig, "max_speed_rpm = -1: must be > 0");

  toml::table beam = config::parse_file("configs/rigs/beam.toml");
  beam["motor"].as_table()->erase("max_speed_rpm");
  refused("beam", beam, "motor.max_speed_rpm: required key is missing");
  // At 3,000 rpm the unbalance weight's torque (1.5 N m) is beyond the magnets' 0.72 N m.
  beam["motor"].as_table()->insert_or_assign("max_speed_rpm", 3000.0);
  refused("beam", beam, "motor.max_speed_rpm = 3000");
  beam["sensor"].as_table()->insert_or_assign("noise_std_V", 11.0);
  refused("beam", beam, "sensor.noise_std_V = 11: must be in [0, 10]");
}

TEST(RigDescription, TheUnbalanceBoundIsTheSupportAmbsLoadCapacityAtTheMaximumSpeed) {
  const rotor::RotorRigConfig rig = rotor::load_rotor_rig("configs/rigs/rotor.toml");
  // (3.3) at the centre, one coil at the 10 A limit, the other off: k_i I_max^2 / (4 I_b).
  EXPECT_NEAR(rotor::load_capacity_N(rig.bearings[0], rig.amplifier), 130.0 * 100.0 / 16.0, 1e-9);
  EXPECT_NEAR(rotor::load_capacity_N(rig.bearings[1], rig.amplifier), 100.0 * 100.0 / 16.0, 1e-9);
  // Independently: the force of (5.8), U w^2, of the bound at 18,000 rpm is the two capacities together.
  const double w = 18000.0 * 2.0 * M_PI / 60.0;
  EXPECT_NEAR(rotor::max_unbalance_kg_m(rig) * w * w, 812.5 + 625.0, 1e-9);
  EXPECT_NEAR(rotor::max_unbalance_kg_m(rig), 4.0458e-4, 1e-8);  // the number the rig file's comment quotes
  // An amplifier that cannot reach the coil limit lowers the capacity: 1 V x 2.5 A/V + 4 A bias = 6.5 A.
  rotor::AmplifierParams weak = rig.amplifier;
  weak.command_limit_V = 1.0;
  EXPECT_NEAR(rotor::load_capacity_N(rig.bearings[0], weak), 130.0 * 6.5 * 6.5 / 16.0, 1e-9);

  // The beam's magnets: 4 c_t I_b k_a u_max = 4 x 0.18 x 1 x 0.5 x 2 = 0.72 N m; the unbalance weight at
  // 1,200 rpm: m_d r_d w^2 l_d = 0.01 x 0.03 x 125.66^2 x 0.05 = 0.237 N m.
  const plant::BeamParameters beam =
      plant::parse_beam_parameters(config::parse_file("configs/rigs/beam.toml"), "");
  EXPECT_NEAR(beam.magnet_torque_capacity_N_m(), 0.72, 1e-12);
  EXPECT_NEAR(beam.max_unbalance_torque_N_m(), 0.01 * 0.03 * std::pow(1200.0 * 2.0 * M_PI / 60.0, 2) * 0.05,
              1e-12);
}

TEST(RigDescription, EveryShippedRigFileIsDescribed) {
  int described = 0;
  for (const auto& entry : std::filesystem::directory_iterator("configs/rigs")) {
    SCOPED_TRACE(entry.path().string());
    const toml::table t = config::parse_file(entry.path().string());
    const std::string kind = t.contains("rotor") ? "rotor" : "beam";
    PlantInfo i;
    EXPECT_NO_THROW(i = describe_rig(kind, t, entry.path().filename().string()));
    EXPECT_GT(i.max_speed_rad_s, 0.0);
    EXPECT_GT(i.clearance_m, 0.0);
    EXPECT_GT(i.command_limit_V, 0.0);
    ++described;
  }
  EXPECT_GE(described, 4);
}

TEST(RigDescription, AnUnknownRigIsRefused) {
  EXPECT_THROW((void)describe_rig("wheel", toml::table{}, "x.toml"), ConfigError);
}

}  // namespace
}  // namespace amb::plant
