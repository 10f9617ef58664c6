#pragma once
// The run-time controller an experiment asks for ([controller] kind), designed and configured (not yet
// activated). amb-shore and amb-sim start here.
#include <memory>

#include "core/control/controller.hpp"
#include "core/design/dre_regulator.hpp"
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

/// True when [controller.regulator] method is "dre", "frozen" or "table" (the time-varying regulators).
bool uses_dre_regulator(const experiment::Experiment& e);

/// The time-varying regulator as make_controller designs it (core/design/dre_regulator.hpp), with the
/// options of design_experiment_regulator and the speed range, method and table step of
/// [controller.regulator]. Throws ConfigError without a time-varying method.
DreRegulatorResult design_experiment_dre_regulator(const experiment::Experiment& e);

}  // namespace amb::control
