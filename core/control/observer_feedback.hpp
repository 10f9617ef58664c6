#pragma once
// Delay-aware observer-based state feedback for a discrete plant with an L-sample input delay.
//
// Plant (zero-order hold at Ts, input applied L samples after it is computed):
//   x[k+1] = Phi x[k] + Gamma u[k-L],   y[k] = C x[k]
// Controller state: the predicted plant state xp = xhat[k|k-1], the buffer of the last L commands
// b = [u[k-L], ..., u[k-1]] (known exactly: the controller sent them), and integrators q of the outputs
// (they remove the offset of constant torques such as the beam motor's weight, (6.7)).
//
//   xp   += Gamma (u_applied - b0_assumed)          when the rig reports what the plant held over [k-1, k)
//                                                   (its fallback or a blend instead of a lost command)
//   xf    = xp + M (y[k] - C xp)                    Kalman filter update (measurement at k)
//   u[k]  = -Kx xf - Kb b - Kq q                    LQR on the augmented state z = [x; b; q]
//   q    += Ts y[k]
//   xp    = Phi xf + Gamma b[0]                     prediction with the command applied over [k, k+1)
//   b     = [b[1..L-1], sat(u[k])]                  the buffer holds what was really sent
//
// The LQR gain comes from the DARE of the augmented system, so the feedback accounts for the delay
// exactly (a discrete predictor). With L = 1 and no cable this is the usual delay-unaware LQG with one
// computation sample. update() is real-time safe.
#include <Eigen/Dense>

#include "core/control/controller.hpp"
#include "core/numerics/state_space.hpp"

namespace amb::control {

struct ObserverFeedbackDesign {
  Eigen::MatrixXd Phi, Gamma, C;  // discrete design plant (inputs: command V, outputs: sensor V)
  Eigen::MatrixXd M;              // Kalman filter gain (n x p)
  Eigen::MatrixXd Kx, Kb, Kq;     // m x n, m x (L m), m x p
  double Ts = 0.0;
  int loop_delay_steps = 1;       // L
};

struct LqgWeights {
  Eigen::VectorXd state;          // diagonal of Q for x (n)
  Eigen::MatrixXd state_matrix;   // full Q for x (n x n); used instead of `state` when not empty
  double buffer = 0.0;            // weight of the buffered commands (usually 0)
  Eigen::VectorXd integral;       // diagonal of Q for q (p); empty: no integrators
  Eigen::VectorXd input;          // diagonal of R (m)
  Eigen::MatrixXd process_noise;  // Qn: covariance of noise entering with the input (m x m)
  Eigen::MatrixXd sensor_noise;   // Rn (p x p)
};

/// Designs the controller for the continuous plant (A, B, C) at sample time Ts and loop delay L >= 1.
/// Throws std::invalid_argument on bad dimensions or L < 1, std::runtime_error if a Riccati fails.
ObserverFeedbackDesign design_delay_lqg(const numerics::StateSpace& plant_continuous, double Ts, int loop_delay_steps,
                                        const LqgWeights& w);

/// The same controller as one discrete state-space system (y -> u, no saturation), for analysis and
/// export. States: [xp; b; q].
numerics::StateSpace to_state_space(const ObserverFeedbackDesign& d);

class ObserverFeedbackController final : public Controller {
 public:
  ObserverFeedbackController(ObserverFeedbackDesign design, std::string name, double command_limit_V,
                             double sensor_limit_V);

  std::string name() const override { return name_; }
  void configure() override;
  void activate() override;
  void update(const ControllerInput& in, ControllerOutput& out) noexcept override;
  void deactivate() noexcept override;
  int loop_delay_steps() const override { return d_.loop_delay_steps; }
  int input_size() const override { return static_cast<int>(d_.C.rows()); }
  int output_size() const override { return static_cast<int>(d_.Gamma.cols()); }
  const ObserverFeedbackDesign& design() const { return d_; }
  /// to_state_space(design()). Not real-time.
  std::optional<numerics::StateSpace> linear_model() const override { return to_state_space(d_); }

 private:
  ObserverFeedbackDesign d_;
  std::string name_;
  double command_limit_V_;
  double sensor_limit_V_;
  Eigen::VectorXd xp_, xf_, b_, q_, y_, e_, u_, last_good_y_;
  Eigen::VectorXd assumed_;  // the command the last prediction took as applied over [k-1, k)
  bool active_ = false;
};

}  // namespace amb::control
