// Strict reading of the rotor rig file: the shipped file parses; bad values are rejected with a message
// naming the key and the value.
#include "core/rig/rotor_config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "core/config/toml_reader.hpp"
#include "core/rotor/rotor_fe.hpp"
#include "core/util/error.hpp"

namespace amb::rotor {
namespace {

std::string rig_text() {
  std::ifstream in("configs/rigs/rotor.toml");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Replaces the first occurrence of `from` (which must exist) and parses the result.
std::string error_after_replacing(const std::string& from, const std::string& to, bool assemble = false) {
  std::string text = rig_text();
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos == std::string::npos) return {};
  text.replace(pos, from.size(), to);
  try {
    const RotorRigConfig rig = parse_rotor_rig(toml::parse(text));
    if (assemble) assemble_rotor_fe(rig.geometry);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(RotorConfigTest, ShippedRigParses) {
  const RotorRigConfig rig = load_rotor_rig("configs/rigs/rotor.toml");
  EXPECT_EQ(rig.geometry.stations_z_m.size(), 50u);
  EXPECT_DOUBLE_EQ(rig.geometry.length_m, 1.23);
  EXPECT_DOUBLE_EQ(rig.geometry.mass_kg, 44.9);
  ASSERT_EQ(rig.bearings.size(), 2u);
  EXPECT_EQ(rig.bearings[0].name, "NDE");
  EXPECT_DOUBLE_EQ(rig.bearings[0].current_gain_N_A, 130.0);
  EXPECT_DOUBLE_EQ(rig.bearings[1].negative_stiffness_N_m, 6.0e5);
  EXPECT_DOUBLE_EQ(rig.bearings[1].air_gap_m, 0.593e-3);
  EXPECT_EQ(rig.exciters.size(), 2u);
  EXPECT_DOUBLE_EQ(rig.sample_rate_hz, 12000.0);
  EXPECT_NEAR(rig.delay.delay_s(), 63.89e-6, 0.01e-6);
}

TEST(RotorConfigTest, NegativeLengthIsRejected) {
  const std::string e = error_after_replacing("length_m = 1.23", "length_m = -1.23");
  EXPECT_NE(e.find("rotor.length_m = -1.23"), std::string::npos) << e;
  EXPECT_NE(e.find("must be > 0"), std::string::npos) << e;
}

TEST(RotorConfigTest, NegativeSectionDiameterIsRejected) {
  const std::string e = error_after_replacing("outer_diameter_m = 0.0486", "outer_diameter_m = -0.0486");
  EXPECT_NE(e.find("rotor.shaft_section[1].outer_diameter_m = -0.0486"), std::string::npos) << e;
}

TEST(RotorConfigTest, ZeroMassIsRejected) {
  std::string e = error_after_replacing("mass_kg = 44.9", "mass_kg = 0");
  EXPECT_NE(e.find("rotor.mass_kg = 0: must be > 0"), std::string::npos) << e;
  e = error_after_replacing("mass_kg = 3.307", "mass_kg = 0.0");
  EXPECT_NE(e.find("rotor.disk[0].mass_kg = 0: must be > 0"), std::string::npos) << e;
}

TEST(RotorConfigTest, MassThatDoesNotAddUpIsRejected) {
  const std::string e = error_after_replacing("mass_kg = 44.9", "mass_kg = 50.0", true);
  EXPECT_NE(e.find("rotor.mass_kg = 50: the shaft and parts add up to"), std::string::npos) << e;
}

TEST(RotorConfigTest, NonMonotoneStationsAreRejected) {
  const std::string e = error_after_replacing("0.2480, 0.2734", "0.2734, 0.2480");
  EXPECT_NE(e.find("rotor.stations_z_m[7] = 0.248"), std::string::npos) << e;
  EXPECT_NE(e.find("stations must increase strictly"), std::string::npos) << e;
}

TEST(RotorConfigTest, PartOffStationIsRejected) {
  const std::string e = error_after_replacing("z_m = 0.4000", "z_m = 0.4100");
  EXPECT_NE(e.find("rotor.disk[0].z_m = 0.41: must coincide with one of rotor.stations_z_m"),
            std::string::npos)
      << e;
}

TEST(RotorConfigTest, UnknownKeyIsRejected) {
  const std::string e = error_after_replacing("bias_current_A = 4.0", "bias_curent_A = 4.0");
  EXPECT_NE(e.find("bias_current_A"), std::string::npos) << e;
  const std::string e2 = error_after_replacing("[amplifier]", "[amplifier]\ngain_typo = 1");
  EXPECT_NE(e2.find("amplifier.gain_typo"), std::string::npos) << e2;
}

TEST(RotorConfigTest, ClearanceMustBeBelowAirGap) {
  const std::string e = error_after_replacing("clearance_m = 0.25e-3", "clearance_m = 0.6e-3");
  EXPECT_NE(e.find("touchdown.clearance_m = 6e-04"), std::string::npos) << e;
}

TEST(RotorConfigTest, ScenarioIsReadStrictly) {
  const toml::table t = toml::parse(R"(
force_law = "linear"
touchdown = false
[speed]
kind = "constant"
speed_rpm = 6000
[[unbalance]]
z_m = 0.4
unbalance_kg_m = 1e-4
phase_deg = 90
)");
  const RotorRigConfig rig = parse_rotor_rig(toml::parse(rig_text()));
  const RotorScenario s = parse_rotor_scenario(&t, rig);
  EXPECT_EQ(s.force_law, ForceLaw::kLinear);
  EXPECT_FALSE(s.touchdown);
  EXPECT_NEAR(s.speed.speed_rad_s(1.0), 6000 * 3.14159265358979 / 30, 1e-9);
  ASSERT_EQ(s.unbalance.size(), 1u);
  EXPECT_NEAR(s.unbalance[0].phase_rad, 3.14159265358979 / 2, 1e-12);
  const toml::table bad = toml::parse("force_law = \"cubic\"\n");
  try {
    parse_rotor_scenario(&bad, rig);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("plant.force_law"), std::string::npos) << e.what();
  }
  const toml::table typo = toml::parse("gravity = 9.81\n");
  EXPECT_THROW(parse_rotor_scenario(&typo, rig), ConfigError);
}

TEST(RotorConfigTest, LinearSolverIsKluByDefaultAndChecked) {
  const RotorRigConfig rig = parse_rotor_rig(toml::parse(rig_text()));
  EXPECT_EQ(parse_rotor_scenario(nullptr, rig).linear_solver, LinearSolverKind::kKlu);
  const toml::table dense = toml::parse("linear_solver = \"dense\"\n");
  EXPECT_EQ(parse_rotor_scenario(&dense, rig).linear_solver, LinearSolverKind::kDense);
  const toml::table klu = toml::parse("linear_solver = \"klu\"\n");
  EXPECT_EQ(parse_rotor_scenario(&klu, rig).linear_solver, LinearSolverKind::kKlu);
  const toml::table bad = toml::parse("linear_solver = \"sparse\"\n");
  try {
    parse_rotor_scenario(&bad, rig);
    FAIL() << "linear_solver = \"sparse\" accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("plant.linear_solver"), std::string::npos) << what;
    EXPECT_NE(what.find("sparse"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace amb::rotor
