#pragma once
// The shore's half of the handover (rig_supervisor.hpp): amb-shore marks its commands
// kCommandSynchronized once its controller has tracked fresh samples for [safety] sync_s without a gap the
// rig's watchdog would see (an uplink outage longer than the watchdog's threshold starts the count again).
// Its observer is driven by what the coils really held (SensorSample.applied_command_V, the fallback's
// commands included), so tracking samples is all it needs to be ready. amb-shore and amb-sim use this one
// rule, and answer_blind() for the samples the uplink lost. REAL-TIME SAFE.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/control/controller.hpp"
#include "core/experiment/experiment.hpp"

namespace amb::safety {

class ShoreSync {
 public:
  explicit ShoreSync(const experiment::Experiment& e)
      : need_(std::max<std::int64_t>(1, std::llround(e.safety.sync_s / e.sample_time_s))),
        gap_(experiment::watchdog_threshold_steps(e)) {}

  /// Sample `step` is answered now. True when the samples answered without such a gap span sync_s.
  bool on_sample(std::int64_t step) noexcept {
    if (start_ < 0 || step - last_ > gap_) start_ = step;
    last_ = step;
    return step - start_ >= need_;
  }
  /// The samples lost between the last one answered and `step`, when few enough to answer blind (at most
  /// the watchdog's threshold; a longer gap has the rig on its fallback, and the observer re-converges on
  /// the samples that follow before the handover); 0 otherwise. Call before on_sample(step).
  std::int64_t blind_steps(std::int64_t step) const noexcept {
    const std::int64_t g = start_ < 0 ? 0 : step - last_ - 1;
    return g > 0 && g <= gap_ ? g : 0;
  }
  /// Steps of the current run of fresh samples.
  std::int64_t tracked_steps() const noexcept { return start_ < 0 ? 0 : last_ - start_; }

 private:
  std::int64_t need_, gap_;
  std::int64_t start_ = -1, last_ = -1;
};

/// Runs `controller` over the `count` samples before `step` that never arrived, with no sensor value
/// (NaN: an observer predicts through them) and nothing known of the coils, so that its clock stays the
/// plant's. Their commands are not sent: the rig holds the last one at their steps, and the next samples'
/// applied voltages tell the observer so. REAL-TIME SAFE (`in` and `out` preallocated by the caller).
inline void answer_blind(control::Controller& controller, std::int64_t step, std::int64_t count,
                         control::ControllerInput& in, control::ControllerOutput& out) noexcept {
  in.sensor_V.size = static_cast<std::size_t>(controller.input_size());
  for (std::size_t i = 0; i < in.sensor_V.size; ++i) in.sensor_V[i] = kNoValue;
  in.applied_command_V.size = 0;
  in.last_applied_from_step = -1;
  for (std::int64_t j = count; j > 0; --j) {
    in.step = step - j;
    controller.update(in, out);
  }
}

}  // namespace amb::safety
