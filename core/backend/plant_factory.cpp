#include "core/backend/plant_factory.hpp"

#include "core/backend/beam_backend.hpp"
#include "core/backend/rotor_backend.hpp"
#include "core/config/toml_reader.hpp"
#include "core/rig/rotor_config.hpp"

namespace amb::plant {

std::unique_ptr<PlantBackend> make_plant(const experiment::Experiment& e) {
  std::unique_ptr<PlantBackend> p;
  if (e.rig == "beam") {
    auto params = parse_beam_parameters(e.rig_table, e.rig_file.filename().string());
    config::TableReader pr(&e.plant_table, "plant");
    auto scenario = parse_beam_scenario(pr, params, e.base_dir.string());
    pr.finish();
    p = std::make_unique<BeamBackend>(params, std::move(scenario));
  } else {
    const auto rig = rotor::parse_rotor_rig(e.rig_table);
    p = rotor::make_rotor_backend(rig, rotor::parse_rotor_scenario(&e.plant_table, rig, e.base_dir.string()));
  }
  p->configure();
  return p;
}

}  // namespace amb::plant
