#pragma once
// The model-based LQG baseline for the flexible rotor: delay-aware LQG (observer_feedback.hpp) on one
// lateral axis of the design model (rotor::axis_design_model, 18 states, NDE/DE volts), sampled at the
// rig rate and replicated to both axes (dissertation 5.1.2: at standstill the x and y planes decouple and
// are identical). With loop_delay_steps = 1 (the computation sample only) it is the delay-unaware
// baseline the TPF controller is compared with (sec. 5.1.4); with a longer loop delay it predicts across
// the cable.
//
// (The former design on the coupled 36-state model (3.12) in its raw modal coordinates met an
// ill-conditioned DARE, cond(X) ~ 1e22, and a loop that did not stabilise the full model. Here the axis
// model is first put into balanced coordinates (numerics::balance_states, SLICOT TB01ID); SB02OD then agrees
// with SciPy, the test's golden check.)
//
// Weights (LqgWeights of observer_feedback.hpp):
//   Q = output_weight C' C (on the sensor volts),   R = input_weight I (on the command volts),
//   integrators on the sensor volts with weight integral_weight (none if 0),
//   Kalman filter: process noise with the input E[ww'] = process_noise I, sensor noise sensor_noise I.
//
// Tuned defaults (tests/control/rotor_baselines_test.cpp checks them on the 92-state full model, ZOH at
// 12 kHz, loop delay 1): the requirement |S|max < 3 (ISO 14839-3 zone A) and an output-sensitivity
// bandwidth >= 50 Hz, and among the designs that meet it the largest delay margin (a grid over
// output_weight and process_noise). Measured: |S|max 2.66 (at 139 Hz), bandwidth 50.6 Hz, stable for
// loop delays 1..8 samples, unstable at 9. With the dissertation's Kalman covariances 5e-2 / 1e-5 the
// bandwidth needs output_weight >= 18 and the margin drops to 6; a larger input-noise covariance (a
// faster estimator that trusts the sensors more) reaches 50 Hz with a smaller state-feedback gain.
// Different weights on the NDE and DE outputs were tried and make |S| much worse.
#include "core/control/lqg_tuning.hpp"
#include "core/control/observer_feedback.hpp"
#include "core/numerics/state_space.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"

namespace amb::control {

/// The design plant: rotor::axis_design_model(models) in balanced state coordinates
/// (numerics::balance_states, core/numerics/balancing.hpp), so that the DAREs are well conditioned; the LQG's
/// Phi, Gamma, C, M and Kx are in these coordinates (the controller's input-output behaviour does not depend
/// on them).
numerics::StateSpace axis_lqg_plant(const rotor::RotorModels& models);

/// The LQG of one axis on axis_lqg_plant(models) (2 inputs, 2 outputs, 18 plant states).
/// Throws std::invalid_argument for loop_delay_steps < 1 or a non-positive scale or noise,
/// std::runtime_error if a Riccati equation fails.
ObserverFeedbackDesign design_axis_lqg(const rotor::RotorModels& models, int loop_delay_steps,
                                       const RotorLqgTuning& tuning = {});

/// The axis design on both axes as one 4-channel design (NDEX, NDEY, DEX, DEY) for
/// ObserverFeedbackController: plant states [x axis (18); y axis (18)], buffer and integrators in the
/// channel order. Same throws as design_axis_lqg, plus amb::ConfigError for a bad rig.
ObserverFeedbackDesign design_rotor_lqg(const rotor::RotorRigConfig& rig, int loop_delay_steps,
                                        const RotorLqgTuning& tuning = {});

/// The same controller as a discrete 4x4 state-space system for StateSpaceController:
/// replicate_axes(to_state_space(design_axis_lqg(...))) (axis_controller.hpp).
numerics::StateSpace rotor_lqg_controller(const rotor::RotorModels& models, int loop_delay_steps,
                                          const RotorLqgTuning& tuning = {});

}  // namespace amb::control
