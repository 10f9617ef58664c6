// The rig description (core/rig/rig_description.hpp): read from the rig files without any model, equal to
// what the simulated backends describe themselves with, and bad files refused naming the key.
#include "core/rig/rig_description.hpp"

#include <gtest/gtest.h>

#include "core/config/toml_reader.hpp"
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

TEST(RigDescription, AnUnknownRigIsRefused) {
  EXPECT_THROW((void)describe_rig("wheel", toml::table{}, "x.toml"), ConfigError);
}

}  // namespace
}  // namespace amb::plant
