#include "core/control/state_space_controller.hpp"

#include <algorithm>
#include <cmath>

#include "core/util/error.hpp"

namespace amb::control {

StateSpaceController::StateSpaceController(numerics::StateSpace model, StateSpaceControllerOptions options)
    : model_(std::move(model)), options_(std::move(options)) {}

void StateSpaceController::configure() {
  model_.validate();
  if (!model_.is_discrete()) {
    throw ConfigError("controller " + options_.name + ": the state-space model must be discrete (Ts > 0)");
  }
  if (model_.inputs() > static_cast<int>(kMaxChannels) || model_.outputs() > static_cast<int>(kMaxChannels)) {
    throw ConfigError("controller " + options_.name + ": at most 8 inputs and outputs (has " +
                      std::to_string(model_.inputs()) + " and " + std::to_string(model_.outputs()) + ")");
  }
  const int n = model_.states();
  xi_ = Eigen::VectorXd::Zero(n);
  xi_next_ = Eigen::VectorXd::Zero(n);
  y_ = Eigen::VectorXd::Zero(model_.inputs());
  last_good_y_ = Eigen::VectorXd::Zero(model_.inputs());
  u_ = Eigen::VectorXd::Zero(model_.outputs());
}

void StateSpaceController::activate() {
  xi_.setZero();
  last_good_y_.setZero();
  active_ = true;
}

void StateSpaceController::update(const ControllerInput& in, ControllerOutput& out) noexcept {
  out.command_V.size = static_cast<std::size_t>(model_.outputs());
  out.saturated = false;
  out.input_rejected = false;
  if (!active_) {
    for (std::size_t i = 0; i < out.command_V.size; ++i) out.command_V[i] = 0.0;
    return;
  }
  const int p = model_.inputs();
  for (int i = 0; i < p; ++i) {
    const double v = static_cast<std::size_t>(i) < in.sensor_V.size ? in.sensor_V[i] : kNoValue;
    y_[i] = accept_sensor_value(v, options_.sensor_limit_V, last_good_y_[i], out.input_rejected);
  }
  u_.noalias() = model_.C * xi_;
  u_.noalias() += model_.D * y_;
  xi_next_.noalias() = model_.A * xi_;
  xi_next_.noalias() += model_.B * y_;
  xi_.swap(xi_next_);
  const double lim = options_.command_limit_V;
  for (int i = 0; i < model_.outputs(); ++i) {
    out.command_V[static_cast<std::size_t>(i)] = bounded_command(u_[i] + options_.output_offset_V, lim, out.saturated);
  }
}

void StateSpaceController::deactivate() noexcept {
  active_ = false;
  if (xi_.size() > 0) xi_.setZero();
}

}  // namespace amb::control
