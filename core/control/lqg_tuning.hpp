#pragma once
// The weights of the rotor's delay-unaware LQG baseline (designed by core/design/rotor_design.hpp) and the
// tunable part of the beam's delay-aware LQG (core/design/beam_design.hpp), with their tuned values as
// defaults: plain data, so that the experiment loader takes the keys' defaults from here without depending
// on the design.
namespace amb::control {

struct RotorLqgTuning {
  double output_weight = 9.8;    ///< 1/V^2 on C'C
  double input_weight = 1.0;     ///< 1/V^2
  double integral_weight = 0.0;  ///< 1/(V s)^2; 0: no integrators
  double process_noise = 3.0;    ///< V^2, entering with the command
  double sensor_noise = 1e-5;    ///< V^2
};

/// The beam LQG's integrator and Kalman filter (`[controller]` keys integral_weight, process_noise,
/// sensor_noise on the beam without a regulator). The defaults are the stiff design every beam experiment
/// uses; a smaller process_noise (a slower observer) and integral_weight soften the loop above its
/// crossover: the differential regulator's unregulated beam baselines (configs/rigs/beam_unbalanced.toml).
struct BeamLqgTuning {
  double integral_weight = 1.0 / (0.002 * 0.002);  ///< 1/(V s)^2 on the sensor voltage's integral; 0: none
  double process_noise = 1e-2;                     ///< V^2, entering with the command
  double sensor_noise = 1e-4;                      ///< V^2
};

}  // namespace amb::control
