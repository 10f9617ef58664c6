#include "core/design/rotor_design.hpp"

#include <stdexcept>
#include <string>

#include "core/design/axis_controller.hpp"
#include "core/numerics/balancing.hpp"

namespace amb::control {
namespace {

void require_positive(const char* field, double v) {
  if (!(v > 0.0)) {
    throw std::invalid_argument(std::string("design_axis_lqg: ") + field + " = " + std::to_string(v) +
                                ": must be > 0");
  }
}

}  // namespace

numerics::StateSpace axis_lqg_plant(const rotor::RotorModels& models) {
  return numerics::balance_states(rotor::axis_design_model(models));
}

ObserverFeedbackDesign design_axis_lqg(const rotor::RotorModels& models, int loop_delay_steps,
                                       const RotorLqgTuning& t) {
  require_positive("output_weight", t.output_weight);
  require_positive("input_weight", t.input_weight);
  require_positive("process_noise", t.process_noise);
  require_positive("sensor_noise", t.sensor_noise);
  if (!(t.integral_weight >= 0.0)) {
    throw std::invalid_argument("design_axis_lqg: integral_weight = " + std::to_string(t.integral_weight) +
                                ": must be >= 0");
  }
  const numerics::StateSpace plant = axis_lqg_plant(models);
  const int p = plant.outputs(), m = plant.inputs();
  LqgWeights w;
  w.state_matrix = t.output_weight * plant.C.transpose() * plant.C;
  w.buffer = 0.0;
  if (t.integral_weight > 0.0) w.integral = Eigen::VectorXd::Constant(p, t.integral_weight);
  w.input = Eigen::VectorXd::Constant(m, t.input_weight);
  w.process_noise = Eigen::MatrixXd::Identity(m, m) * t.process_noise;
  w.sensor_noise = Eigen::MatrixXd::Identity(p, p) * t.sensor_noise;
  return design_delay_lqg(plant, 1.0 / models.rig.sample_rate_hz, loop_delay_steps, w);
}

ObserverFeedbackDesign design_rotor_lqg(const rotor::RotorRigConfig& rig, int loop_delay_steps,
                                        const RotorLqgTuning& tuning) {
  return replicate_axes(design_axis_lqg(rotor::build_rotor_models(rig), loop_delay_steps, tuning));
}

numerics::StateSpace rotor_lqg_controller(const rotor::RotorModels& models, int loop_delay_steps,
                                          const RotorLqgTuning& tuning) {
  return replicate_axes(to_state_space(design_axis_lqg(models, loop_delay_steps, tuning)));
}

}  // namespace amb::control
