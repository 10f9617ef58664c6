#pragma once
// The shore controller's interface, with the ros2_control lifecycle:
//
//   configure()  allocate, validate, may throw ConfigError      (not real-time)
//   activate()   reset internal state; cheap, no allocation      (not real-time, but bounded)
//   update()     one sampling period                             (REAL-TIME SAFE: no allocation,
//                                                                 no blocking, no exceptions, no logging)
//   deactivate() go to the safe state (zero command)             (real-time safe)
//
// amb-shore, amb-sim and the tests host a Controller the same way; a simulated plant and the hardware
// are indistinguishable to it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/numerics/state_space.hpp"
#include "core/util/channels.hpp"

namespace amb::control {

/// One sensor sample as the controller sees it.
struct ControllerInput {
  std::int64_t step = 0;
  ChannelVector sensor_V;  // NaN entries mean "no value" (lost or rejected)
  double speed_rad_s = 0.0;
  double rotor_angle_rad = 0.0;
  /// The from_step of the command the plant held over the interval before this sample, as the rig reports
  /// it (-1: none yet or not known). A controller that models the commands in flight can correct its
  /// observer with what the plant really got.
  std::int64_t last_applied_from_step = -1;
  /// The voltages the coils held over that interval, whoever computed them (the shore's command, the rig's
  /// fallback, a blend of the two); size 0: not known. An observer driven by the plant's input uses these.
  ChannelVector applied_command_V;
  /// amb::msg::kRigMode* of that interval (0: the shore's commands).
  std::uint32_t rig_mode = 0;
  /// The plant's truth at this sample as the controller's design state [x; w; d], or empty. Only amb-sim
  /// fills it ([controller.regulator] feedback = "state", core/backend/rotor_design_truth.hpp); it points into the
  /// caller's buffer, valid for the update() call.
  std::span<const double> design_truth;
};

struct ControllerOutput {
  ChannelVector command_V;
  bool saturated = false;       // the output was clipped to the command range
  bool input_rejected = false;  // a non-finite or out-of-range input was replaced by the model's estimate
};

/// The one rule for untrusted sensor numbers, shared by every controller: a finite value within
/// +-limit is taken (and remembered); anything else (NaN, Inf, out of range) is replaced by the last good
/// value and flagged. REAL-TIME SAFE.
inline double accept_sensor_value(double v, double limit, double& last_good, bool& rejected) noexcept {
  if (std::isfinite(v) && std::abs(v) <= limit) {
    last_good = v;
    return v;
  }
  rejected = true;
  return last_good;
}

/// The one rule for what may reach an actuator: non-finite becomes 0, the rest is clipped to +-limit;
/// either sets `saturated`. REAL-TIME SAFE.
inline double bounded_command(double v, double limit, bool& saturated) noexcept {
  if (!std::isfinite(v)) {
    saturated = true;
    return 0.0;
  }
  if (v > limit || v < -limit) {
    saturated = true;
    return std::clamp(v, -limit, limit);
  }
  return v;
}

class Controller {
 public:
  virtual ~Controller() = default;
  Controller() = default;
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;
  Controller(Controller&&) = delete;
  Controller& operator=(Controller&&) = delete;

  /// Short identifier used in logs and ControllerStatus ("beam_lqg", "tpf", "pid", "ss").
  virtual std::string name() const = 0;
  virtual void configure() = 0;
  virtual void activate() = 0;
  /// REAL-TIME SAFE. Computes the command from sample `in`; the command is applied loop_delay_steps()
  /// samples after in.step (uplink + downlink + one computation sample).
  virtual void update(const ControllerInput& in, ControllerOutput& out) noexcept = 0;
  /// REAL-TIME SAFE. After update(): the commands the controller expects to compute from the next
  /// `steps` samples if none of them came, its model's own prediction in place of the measurements
  /// (packetized predictive control: the rig plays them when the commands after this one do not reach
  /// it). out[i * output_size() + c] is channel c of the command from sample in.step + 1 + i, bounded as
  /// update()'s are; out holds at least steps * output_size() values. Returns the steps written: at most
  /// max_forecast_steps(), 0 for a controller that does not forecast.
  virtual int forecast(int steps, std::span<double> out) noexcept {
    (void)steps;
    (void)out;
    return 0;
  }
  /// The most steps forecast() gives (0: none). Not real-time.
  virtual int max_forecast_steps() const { return 0; }
  /// REAL-TIME SAFE. Leaves the controller in its safe state.
  virtual void deactivate() noexcept = 0;
  /// The loop delay, in samples, that the controller was designed for.
  virtual int loop_delay_steps() const = 0;
  /// Input and output channel counts.
  virtual int input_size() const = 0;
  virtual int output_size() const = 0;
  /// The controller as a discrete LTI system, sensor volts -> command volts at the sample time, without
  /// input screening or saturation: what amb-design margin closes around the plant. std::nullopt for a
  /// controller that has no such model. Not real-time.
  virtual std::optional<numerics::StateSpace> linear_model() const { return std::nullopt; }
};

}  // namespace amb::control
