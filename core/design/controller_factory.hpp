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

/// The beam regulator's random walk of the input disturbance (the motor's weight torque), V^2 per sample.
inline constexpr double kBeamDisturbanceNoise_V2 = 1e-6;

/// The unbalance regulator's options from an experiment's [controller] and [controller.regulator] (the
/// TPF's noise covariances, integrator, notch and predictor; the loop delay it is designed for). Throws
/// ConfigError for a bad target or predictor name.
UnbalanceRegulatorOptions regulator_options(const experiment::Experiment& e);

/// The experiment's regulator as make_controller designs it: on the rotor over its TPF gain
/// (design_unbalance_regulator), on the beam with the full-predictor LQR (design_beam_regulator, the beam's
/// noise covariances, no integrator, the motor's weight estimated). Throws ConfigError without
/// [controller.regulator].
UnbalanceRegulatorResult design_experiment_regulator(const experiment::Experiment& e);

}  // namespace amb::control
