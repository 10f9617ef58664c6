#pragma once
// A discrete linear controller  xi[k+1] = Ac xi[k] + Bc y[k],  u[k] = Cc xi[k] + Dc y[k]  hosted behind
// the Controller interface. Every model-based controller of the project is exported in this form, and
// a controller designed elsewhere (MATLAB) and saved as a .mat with A, B, C, D, Ts loads into it.
//
// update() is real-time safe: all vectors are sized in configure(); the products use Eigen's no-alias
// products on preallocated storage.
//
// Untrusted input: a non-finite sample, or one beyond the sensor range, is rejected (the last good
// value of that channel is held) and flagged. The output is clipped to +-command_limit_V, and a
// non-finite output (which only a broken design can produce) is replaced by zero.
#include <string>

#include "core/control/controller.hpp"
#include "core/numerics/state_space.hpp"

namespace amb::control {

struct StateSpaceControllerOptions {
  std::string name = "ss";
  int loop_delay_steps = 1;       // what the design assumed
  double command_limit_V = 10.0;
  double sensor_limit_V = 10.0;   // |y| beyond this is rejected
  /// Optional output offset (for example a bias current expressed in volts).
  double output_offset_V = 0.0;
};

class StateSpaceController final : public Controller {
 public:
  StateSpaceController(numerics::StateSpace model, StateSpaceControllerOptions options);

  std::string name() const override { return options_.name; }
  void configure() override;
  void activate() override;
  void update(const ControllerInput& in, ControllerOutput& out) noexcept override;
  void deactivate() noexcept override;
  int loop_delay_steps() const override { return options_.loop_delay_steps; }
  int input_size() const override { return static_cast<int>(model_.B.cols()); }
  int output_size() const override { return static_cast<int>(model_.C.rows()); }

  const numerics::StateSpace& model() const { return model_; }
  /// The model as given (the output offset, an affine term, is not part of it). Not real-time.
  std::optional<numerics::StateSpace> linear_model() const override { return model_; }

 private:
  numerics::StateSpace model_;
  StateSpaceControllerOptions options_;
  Eigen::VectorXd xi_, xi_next_, y_, u_, last_good_y_;
  bool active_ = false;
};

}  // namespace amb::control
