#pragma once
// A model-based controller for the flexible rotor: delay-aware LQG (observer_feedback.hpp) on the
// 36-state design model (3.12), sampled at 12 kHz. With design_loop_delay_steps = 1 it is the
// delay-unaware model-based baseline; with the experiment's loop delay it predicts across the cable.
//
// Weights: outputs (sensor volts) weighted as Q = C' Wy C with 1/(0.04 V)^2 (5 um at 8 mV/um), inputs
// 1/(1 V)^2, light integrators on the sensor voltages against gravity; the Kalman filter uses the
// dissertation's input and output noise covariances 5e-2 and 1e-5 (section 5.1.3).
#include "core/control/observer_feedback.hpp"
#include "core/rotor/rotor_config.hpp"

namespace amb::control {

struct RotorLqgTuning {
  double output_scale_V = 0.04;
  double input_scale_V = 1.0;
  double integral_scale_V_s = 2e-4;
  double process_noise = 5e-2;
  double sensor_noise = 1e-5;
};

ObserverFeedbackDesign design_rotor_lqg(const rotor::RotorRigConfig& rig, int loop_delay_steps,
                                        const RotorLqgTuning& tuning = {});

}  // namespace amb::control
