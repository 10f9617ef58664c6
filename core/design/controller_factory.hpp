#pragma once
// The run-time controller an experiment asks for ([controller] kind), designed and configured (not yet
// activated). amb-shore and amb-sim start here.
#include <memory>

#include "core/control/controller.hpp"
#include "core/experiment/experiment.hpp"

namespace amb::control {

/// The controller, configured. Throws ConfigError naming the key and the value.
std::unique_ptr<Controller> make_controller(const experiment::Experiment& e);

}  // namespace amb::control
