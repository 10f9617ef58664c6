#pragma once
// The run-time controller an experiment asks for ([controller] kind), designed and configured (not yet
// activated). amb-shore and amb-sim start here.
#include <memory>

#include "core/control/controller.hpp"
#include "core/design/unbalance_regulator.hpp"
#include "core/experiment/experiment.hpp"

namespace amb::control {

/// The controller, configured. Throws ConfigError naming the key and the value.
std::unique_ptr<Controller> make_controller(const experiment::Experiment& e);

/// The unbalance regulator's options from an experiment's [controller] and [controller.regulator] (the
/// TPF's noise covariances, integrator, notch and predictor; the loop delay it is designed for). Throws
/// ConfigError for a bad target or predictor name.
UnbalanceRegulatorOptions regulator_options(const experiment::Experiment& e);

}  // namespace amb::control
