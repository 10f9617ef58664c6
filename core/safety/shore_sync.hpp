#pragma once
// The shore's half of the handover (rig_supervisor.hpp): amb-shore marks its commands
// kCommandSynchronized once its controller has tracked fresh samples for [safety] sync_s without a gap the
// rig's watchdog would see (an uplink outage longer than the watchdog's threshold starts the count again).
// Its observer is driven by what the coils really held (SensorSample.applied_command_V, the fallback's
// commands included), so tracking samples is all it needs to be ready. amb-shore and amb-sim use this one
// rule. REAL-TIME SAFE.
#include <algorithm>
#include <cmath>
#include <cstdint>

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
  /// Steps of the current run of fresh samples.
  std::int64_t tracked_steps() const noexcept { return start_ < 0 ? 0 : last_ - start_; }

 private:
  std::int64_t need_, gap_;
  std::int64_t start_ = -1, last_ = -1;
};

}  // namespace amb::safety
