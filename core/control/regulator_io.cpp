#include "core/control/regulator_io.hpp"

#include <algorithm>
#include <cmath>

namespace amb::control {

void RegulatorIo::configure(int m, int L) {
  L_ = L;
  buffer_ = Eigen::MatrixXd::Zero(m, L);
  history_ = Eigen::MatrixXd::Zero(m, kHistory);
  assumed_ = Eigen::VectorXd::Zero(m);
  buffer_step_.assign(static_cast<std::size_t>(L), -1);
  history_step_.assign(static_cast<std::size_t>(kHistory), -1);
  notch_z_.assign(static_cast<std::size_t>(m), BiquadState{});
  reset();
}

void RegulatorIo::reset() noexcept {
  buffer_.setZero();
  history_.setZero();
  assumed_.setZero();
  std::fill(buffer_step_.begin(), buffer_step_.end(), -1);
  std::fill(history_step_.begin(), history_step_.end(), -1);
  for (auto& z : notch_z_) z = BiquadState{};
  assumed_step_ = -1;
  head_ = 0;
  last_good_y_ = ChannelVector{};
}

bool RegulatorIo::applied_delta(const ControllerInput& in, Eigen::VectorXd& delta) noexcept {
  const auto p = assumed_.size();
  const std::int64_t f = in.last_applied_from_step;
  if (in.applied_command_V.size >= static_cast<std::size_t>(p)) {
    bool differs = false;
    for (long i = 0; i < p; ++i) {
      const double v = in.applied_command_V[static_cast<std::size_t>(i)];
      delta[i] = std::isfinite(v) ? v - assumed_[i] : 0.0;
      differs = differs || delta[i] != 0.0;
    }
    return differs;
  }
  if (f >= 0 && f != assumed_step_ && history_step_[static_cast<std::size_t>(f % kHistory)] == f) {
    delta = history_.col(f % kHistory) - assumed_;
    return true;
  }
  return false;
}

std::uint32_t RegulatorIo::read_sensors(const ControllerInput& in, const Biquad& notch, double limit,
                                        Eigen::VectorXd& y, bool& rejected) noexcept {
  std::uint32_t missing = 0;
  for (long i = 0; i < y.size(); ++i) {
    const auto c = static_cast<std::size_t>(i);
    const double raw = c < in.sensor_V.size ? in.sensor_V[c] : kNoValue;
    bool bad = false;
    const double v = accept_sensor_value(raw, limit, last_good_y_[c], bad);
    if (bad) missing |= 1u << i;
    rejected = rejected || bad;
    y[i] = advance(notch, notch_z_[c], v);
  }
  return missing;
}

void RegulatorIo::push(const Eigen::VectorXd& u, std::int64_t step) noexcept {
  assumed_ = buffer_.col(head_);
  buffer_.col(head_) = u;
  history_.col(step % kHistory) = u;
  assumed_step_ = buffer_step_[static_cast<std::size_t>(head_)];
  buffer_step_[static_cast<std::size_t>(head_)] = step;
  history_step_[static_cast<std::size_t>(step % kHistory)] = step;
  head_ = (head_ + 1) % L_;
}

}  // namespace amb::control
