#pragma once
// The simulated plant an experiment asks for: its rig file and [plant] scenario turned into a configured,
// reset backend (the beam or the rotor). amb-rig and amb-sim start here.
#include <memory>

#include "core/experiment/experiment.hpp"
#include "core/plant/plant.hpp"

namespace amb::plant {

/// The plant backend for the experiment's rig, configured and reset. Throws ConfigError naming the key.
std::unique_ptr<PlantBackend> make_plant(const experiment::Experiment& e);

}  // namespace amb::plant
