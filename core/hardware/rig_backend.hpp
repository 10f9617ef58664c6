#pragma once
// What amb-rig drives, from the experiment's [hardware] table: the simulated plant of the rig file
// (core/backend/plant_factory.hpp), a board over UDP (udp_backend.hpp) or a DAQ card through comedilib
// (comedi_backend.hpp). Switching an experiment from simulation to hardware is that one table.
#include <memory>

#include "core/experiment/experiment.hpp"
#include "core/plant/plant.hpp"

namespace amb::hardware {

/// The backend, configured (a board answered, a card opened and set to zero volts). Throws ConfigError
/// naming the key and the value before anything moves.
std::unique_ptr<plant::PlantBackend> make_rig_backend(const experiment::Experiment& e);

}  // namespace amb::hardware
