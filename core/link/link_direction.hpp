#pragma once
// The model of one link direction: immutable, built (and checked) once from a DirectionConfig. Its random
// state lives apart in an ImpairmentState, so that the same model serves the lockstep and the realtime
// channel, a test, and a replay.
//
// What happens to a message sent at time s (seconds since the start of the run), in this order:
//   1. every random stream draws for the message (jitter, loss, duplicate), whatever follows;
//   2. sent inside an outage window -> lost (Fate::kLostOutage);
//   3. lost by the loss model -> lost (Fate::kLostRandom);
//   4. otherwise delivered after delay = max(0, D_send(s) + jitter), D_send(s) = the profile's
//      delay_for_send_time(s); the channel then applies the order policy;
//   5. a delivered message is duplicated with duplicate.probability; the copy follows the original after
//      duplicate.delay_s and is exempt from the order policy (it is stale by nature: the receiver keeps
//      the newest by step).
#include <cstddef>
#include <string>
#include <vector>

#include "core/link/delay_profile.hpp"
#include "core/link/impairments.hpp"
#include "core/link/link_config.hpp"

namespace amb::link {

enum class Fate { kDelivered, kLostOutage, kLostRandom };

struct MessageFate {
  Fate fate = Fate::kDelivered;
  double deterministic_delay_s = 0.0;  // from the profile (0 when lost)
  double jitter_s = 0.0;               // as drawn, before the clamp at zero delay
  double delay_s = 0.0;                // max(0, deterministic + jitter) (0 when lost)
  bool duplicated = false;

  bool delivered() const noexcept { return fate == Fate::kDelivered; }
};

class LinkDirection {
 public:
  /// Validates `config` (keys prefixed with `path`, e.g. "link.uplink") and builds its delay profile.
  /// Throws amb::ConfigError.
  LinkDirection(const DirectionConfig& config, std::string path);

  const DirectionConfig& config() const noexcept { return config_; }
  const DelayProfile& profile() const noexcept { return profile_; }
  const std::string& path() const noexcept { return path_; }
  double nominal_delay_s() const noexcept { return profile_.nominal_delay_s(); }

  /// Whether a message sent at t_s falls in an outage window [start_s, end_s). REAL-TIME SAFE.
  bool in_outage(double t_s) const noexcept;

  /// Draws the fate of the next message, sent at send_time_s; advances `state`. REAL-TIME SAFE.
  MessageFate fate(double send_time_s, ImpairmentState& state) const noexcept;

  /// A practical upper bound of a message's time in the link (max D, jitter up to its 1 - 1e-6 quantile
  /// for unbounded distributions, plus the duplicate delay), for sizing buffers.
  double delay_bound_s() const noexcept;

 private:
  DirectionConfig config_;
  std::string path_;
  DelayProfile profile_;
  std::vector<double> outage_start_s_;  // merged, sorted, disjoint
  std::vector<double> outage_end_s_;
};

/// Messages in flight that a realtime channel should hold for a sender at 1 / sample_time_s:
/// 2 * ceil(delay_bound_s / Ts) + 64, at most 2^20.
std::size_t recommended_capacity(const LinkDirection& direction, double sample_time_s);

}  // namespace amb::link
