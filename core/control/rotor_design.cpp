#include "core/control/rotor_design.hpp"

#include "core/rotor/rotor_models.hpp"

namespace amb::control {

ObserverFeedbackDesign design_rotor_lqg(const rotor::RotorRigConfig& rig, int loop_delay_steps,
                                        const RotorLqgTuning& t) {
  const rotor::RotorModels models = rotor::build_rotor_models(rig);
  const numerics::StateSpace plant = rotor::design_model(models, 0.0);
  const int p = plant.outputs(), m = plant.inputs();
  LqgWeights w;
  const Eigen::MatrixXd Wy = Eigen::MatrixXd::Identity(p, p) / (t.output_scale_V * t.output_scale_V);
  w.state_matrix = plant.C.transpose() * Wy * plant.C;
  w.buffer = 0.0;
  w.integral = Eigen::VectorXd::Constant(p, 1.0 / (t.integral_scale_V_s * t.integral_scale_V_s));
  w.input = Eigen::VectorXd::Constant(m, 1.0 / (t.input_scale_V * t.input_scale_V));
  w.process_noise = Eigen::MatrixXd::Identity(m, m) * t.process_noise;
  w.sensor_noise = Eigen::MatrixXd::Identity(p, p) * t.sensor_noise;
  return design_delay_lqg(plant, 1.0 / rig.sample_rate_hz, loop_delay_steps, w);
}

}  // namespace amb::control
