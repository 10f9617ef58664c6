#pragma once
// The weights of the rotor's delay-unaware LQG baseline (designed by core/design/rotor_design.hpp), with
// their tuned values as defaults: plain data, so that the experiment loader takes the keys' defaults from
// here without depending on the design.
namespace amb::control {

struct RotorLqgTuning {
  double output_weight = 9.8;    ///< 1/V^2 on C'C
  double input_weight = 1.0;     ///< 1/V^2
  double integral_weight = 0.0;  ///< 1/(V s)^2; 0: no integrators
  double process_noise = 3.0;    ///< V^2, entering with the command
  double sensor_noise = 1e-5;    ///< V^2
};

}  // namespace amb::control
