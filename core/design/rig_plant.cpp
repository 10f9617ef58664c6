#include "core/design/rig_plant.hpp"

#include <numbers>

#include "core/config/toml_reader.hpp"
#include "core/design/beam_design.hpp"
#include "core/numerics/discretize.hpp"
#include "core/plant/beam_model.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"

namespace amb::control {

numerics::StateSpace rig_linear_plant(const experiment::Experiment& e, double speed_rad_s, std::string& description) {
  numerics::StateSpace continuous;
  if (e.rig == "rotor") {
    const rotor::RotorModels models = rotor::build_rotor_models(rotor::parse_rotor_rig(e.rig_table));
    continuous = rotor::full_model(models, speed_rad_s);
    description = "rotor full model (3.10), " + std::to_string(continuous.states()) + " states at " +
                  config::format_number(speed_rad_s * 30.0 / std::numbers::pi) + " rpm";
  } else {
    continuous = beam_design_plant(plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string()));
    description = "beam design model (6.8), " + std::to_string(continuous.states()) + " states";
  }
  return numerics::c2d_zoh(continuous, e.sample_time_s);
}

}  // namespace amb::control
