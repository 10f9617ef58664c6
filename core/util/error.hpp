#pragma once
// User-facing errors. A ConfigError is a user's mistake (bad config, bad file, bad command line):
// its message names the field and the value, and every binary turns it into exit status 2.
// Programmer mistakes use assert().
#include <stdexcept>
#include <string>

namespace amb {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Exit status of every binary for bad input (config, .mat, command line).
inline constexpr int kExitBadInput = 2;
/// Exit status when the run itself failed (a process died, the outcome could not be determined).
inline constexpr int kExitRunFailed = 1;
/// A realtime run that completed with every stream logged, but the host did not keep the sample rate (the
/// summary's realtime section says why): the results are not what the controller was designed for.
inline constexpr int kExitRealtimeNotSustained = 3;

}  // namespace amb
