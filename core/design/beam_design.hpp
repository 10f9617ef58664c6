#pragma once
// The first stabilising controller for the balancing beam: delay-aware LQG (observer_feedback.hpp)
// designed on the linearised model (6.8), in the units the rig speaks (command V in, sensor V out).
#include "core/control/lqg_tuning.hpp"
#include "core/control/observer_feedback.hpp"
#include "core/plant/beam_model.hpp"

namespace amb::control {

/// (6.8) with the amplifier transconductance and sensor gain folded in: u in V, y in V.
numerics::StateSpace beam_design_plant(const plant::BeamParameters& p);

/// The weights: Bryson's rule with 1 mrad of angle, 0.1 rad/s of rate and 0.3 V of command, and from t the
/// integrator on the sensor voltage and the Kalman noise (entering with the input, on the sensor).
LqgWeights beam_lqg_weights(const BeamLqgTuning& t);

/// beam_lqg_weights of the defaults: an integrator of 1/(0.002 V s)^2, Kalman noise 1e-2 V^2 entering with
/// the input and 1e-4 V^2 on the sensor.
LqgWeights default_beam_weights();

ObserverFeedbackDesign design_beam_lqg(const plant::BeamParameters& p, int loop_delay_steps,
                                       const LqgWeights& w);

}  // namespace amb::control
