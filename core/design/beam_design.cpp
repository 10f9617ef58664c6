#include "core/design/beam_design.hpp"

namespace amb::control {

numerics::StateSpace beam_design_plant(const plant::BeamParameters& p) {
  const plant::BeamModel model(p, plant::SpeedProfile());
  const auto lin = model.linearized();
  numerics::StateSpace s;
  s.A = lin.A;
  s.B = lin.B * p.transconductance_A_per_V;
  s.C = lin.C * p.sensor_gain_V_per_rad;
  s.D = Eigen::MatrixXd::Zero(1, 1);
  s.input_names = {"THETA_cmd_V"};
  s.output_names = {"THETA_sensor_V"};
  s.state_names = {"theta_rad", "theta_dot_rad_s"};
  return s;
}

LqgWeights beam_lqg_weights(const BeamLqgTuning& t) {
  LqgWeights w;
  w.state = Eigen::Vector2d(1.0 / (1e-3 * 1e-3), 1.0 / (0.1 * 0.1));
  w.buffer = 0.0;
  if (t.integral_weight > 0.0) w.integral = Eigen::VectorXd::Constant(1, t.integral_weight);
  w.input = Eigen::VectorXd::Constant(1, 1.0 / (0.3 * 0.3));
  w.process_noise = Eigen::MatrixXd::Constant(1, 1, t.process_noise);
  w.sensor_noise = Eigen::MatrixXd::Constant(1, 1, t.sensor_noise);
  return w;
}

LqgWeights default_beam_weights() { return beam_lqg_weights(BeamLqgTuning{}); }

ObserverFeedbackDesign design_beam_lqg(const plant::BeamParameters& p, int loop_delay_steps,
                                       const LqgWeights& w) {
  return design_delay_lqg(beam_design_plant(p), 1.0 / p.sample_rate_hz, loop_delay_steps, w);
}

}  // namespace amb::control
