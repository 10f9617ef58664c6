// The fallback controller each shipped rig file carries ([fallback], core/rig/fallback_gains.hpp) holds
// that rig: the discrete closed loop of the rig's linear plant (the rotor's 92-state full model, the
// beam's design model) and the fallback PID, through one sample of loop delay (the computation sample:
// the fallback runs inside amb-rig), is Schur stable. A gain set tuned for another sample rate fails here
// (the 12 kHz rotor gains at 6 kHz: radius 1.004), which is what the last case shows.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/design/closed_loop.hpp"
#include "core/design/rig_plant.hpp"
#include "core/safety/rig_supervisor.hpp"

namespace amb::safety {
namespace {

namespace fs = std::filesystem;

experiment::Experiment experiment_on(const std::string& rig, const std::string& rig_file) {
  const fs::path dir = fs::temp_directory_path() / ("amb_fallback_design_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path f = dir / (fs::path(rig_file).stem().string() + ".toml");
  std::ofstream(f) << "name = \"fallback_design\"\nrig = \"" << rig << "\"\nrig_file = \""
                   << fs::absolute(rig_file).string() << "\"\nmode = \"lockstep\"\nduration_s = 0.01\n"
                   << (rig == "beam" ? "[controller]\nkind = \"lqg\"\n" : "[controller]\nkind = \"pid\"\n");
  return experiment::load_experiment(f);
}

double fallback_radius(const experiment::Experiment& e) {
  std::string what;
  const numerics::StateSpace plant = control::rig_linear_plant(e, 0.0, what);
  return control::closed_loop_spectral_radius(plant, fallback_model(e), 1);
}

struct RigCase {
  const char* rig;
  const char* file;
};

class ShippedRig : public ::testing::TestWithParam<RigCase> {};

TEST_P(ShippedRig, FallbackHoldsTheRigThroughTheComputationSample) {
  const experiment::Experiment e = experiment_on(GetParam().rig, GetParam().file);
  ASSERT_TRUE(e.fallback_gains.present) << GetParam().file << " has no [fallback]";
  const double rho = fallback_radius(e);
  RecordProperty("spectral_radius", std::to_string(rho));
  EXPECT_LT(rho, 1.0) << GetParam().file;
}

INSTANTIATE_TEST_SUITE_P(Rigs, ShippedRig,
                         ::testing::Values(RigCase{"beam", "configs/rigs/beam.toml"},
                                           RigCase{"beam", "configs/rigs/beam_12khz.toml"},
                                           RigCase{"beam", "configs/rigs/beam_unbalanced.toml"},
                                           RigCase{"beam", "configs/rigs/beam_12khz_unbalanced.toml"},
                                           RigCase{"rotor", "configs/rigs/rotor.toml"},
                                           RigCase{"rotor", "configs/rigs/rotor_6khz.toml"},
                                           RigCase{"rotor", "configs/rigs/rotor_8khz.toml"}));

TEST(FallbackDesign, GainsForAnotherRateDoNotHold) {
  // The 12 kHz rotor gains on the 6 kHz rig: the check above can fail.
  experiment::Experiment e = experiment_on("rotor", "configs/rigs/rotor_6khz.toml");
  const experiment::Experiment e12 = experiment_on("rotor", "configs/rigs/rotor.toml");
  e.fallback_gains = e12.fallback_gains;
  EXPECT_GT(fallback_radius(e), 1.0);
}

}  // namespace
}  // namespace amb::safety
