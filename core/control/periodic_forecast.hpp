#pragma once
// A forecast of a rotating machine's next commands from its own history (packetized predictive control at
// speed, `[realtime] forecast = "periodic"`). At a steady speed the commands that hold an unbalanced rotor
// repeat with the revolution: its 1X and higher orders are most of how they move from sample to sample,
// and no observer without the unbalance in its model predicts them. So, with N = 2 pi / (omega Ts) the
// samples of one revolution at the present speed, the command i samples ahead is forecast as the present
// command plus the change the commands made over the same i samples one revolution earlier:
//
//   u(k + i) = u(k) + U(k + i - N) - U(k - N),   i = 1 .. steps,
//
// U the recorded commands, linearly interpolated between samples (N is not a whole number of samples in
// general). Exact for commands periodic in the revolution at constant speed; the ramp of a run-up makes an
// error of the order of the change of N over the horizon. Needs N >= steps (the forecast reaches no
// further than the present) and the revolution before in the history; otherwise forecast() gives nothing
// and the caller falls back (the controller's own forecast, or none).
//
// record() and forecast() are REAL-TIME SAFE: the history is a fixed ring made by the constructor.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/util/channels.hpp"

namespace amb::control {

class PeriodicForecast {
 public:
  /// `history_steps`: the longest revolution it covers, in samples. Not real-time.
  PeriodicForecast(std::size_t channels, std::size_t history_steps, double sample_time_s, double limit_V);

  /// The command sent for sample `step` (steps in increasing order; a gap leaves the skipped samples
  /// unknown).
  void record(std::int64_t step, const ChannelVector& command_V) noexcept;

  /// After record(step, ...): the next `steps` commands at `speed_rad_s`, into out[i * channels + c] for
  /// the command of sample step + 1 + i, each bounded to +-limit_V. Returns steps, or 0 when the speed is
  /// too low or too high for the history and the horizon, or a sample it needs is unknown or not finite.
  int forecast(std::int64_t step, double speed_rad_s, int steps, std::span<double> out) const noexcept;

 private:
  /// The recorded command of fractional sample t on channel c by linear interpolation; false when one of
  /// the two samples is unknown.
  bool at(double t, std::size_t c, double& v) const noexcept;

  std::size_t channels_;
  std::size_t size_;
  double ts_, limit_V_;
  std::vector<double> values_;      // size_ x channels_, row step % size_
  std::vector<std::int64_t> step_;  // the step each row holds (-1: none)
};

}  // namespace amb::control
