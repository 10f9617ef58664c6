#pragma once
// A labelled phase of an experiment ([[windows]] of the experiment file), reported separately.
#include <string>

namespace amb::experiment {

/// One phase of the experiment, in simulated time (seconds since the start of the run).
struct PhaseWindow {
  std::string label;  // at most 63 characters in the file
  double t0_s = 0.0;
  double t1_s = 0.0;
  /// Counts towards the run's verdicts (ISO zone, API 617, the 0-pk limit). false for a transient such
  /// as the lift-off from the touchdown bearings, which is reported but not judged.
  bool judged = true;
};

}  // namespace amb::experiment
