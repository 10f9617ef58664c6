#include "core/link/link_direction.hpp"

#include <algorithm>
#include <cmath>

namespace amb::link {

namespace {

// Validation comes first so that the profile is built from a checked config.
const DirectionConfig& validated(const DirectionConfig& config, const std::string& path) {
  validate_direction_config(config, path);
  return config;
}

}  // namespace

LinkDirection::LinkDirection(const DirectionConfig& config, std::string path)
    : config_(validated(config, path)), path_(std::move(path)), profile_(config_, path_) {
  std::vector<OutageWindow> windows = config_.outages;
  std::sort(windows.begin(), windows.end(),
            [](const OutageWindow& a, const OutageWindow& b) { return a.start_s < b.start_s; });
  for (const OutageWindow& w : windows) {
    if (w.end_s <= w.start_s) continue;  // empty window
    if (!outage_end_s_.empty() && w.start_s <= outage_end_s_.back()) {
      outage_end_s_.back() = std::max(outage_end_s_.back(), w.end_s);
    } else {
      outage_start_s_.push_back(w.start_s);
      outage_end_s_.push_back(w.end_s);
    }
  }
}

bool LinkDirection::in_outage(double t_s) const noexcept {
  const auto it = std::upper_bound(outage_start_s_.begin(), outage_start_s_.end(), t_s);
  if (it == outage_start_s_.begin()) return false;
  const std::size_t i = static_cast<std::size_t>(it - outage_start_s_.begin()) - 1;
  return t_s < outage_end_s_[i];
}

MessageFate LinkDirection::fate(double send_time_s, ImpairmentState& state) const noexcept {
  MessageFate f;
  f.jitter_s = state.jitter.next();
  const bool lost = state.loss.next_lost();
  const bool duplicated = state.duplicate.next_duplicated();
  if (in_outage(send_time_s)) {
    f.fate = Fate::kLostOutage;
    return f;
  }
  if (lost) {
    f.fate = Fate::kLostRandom;
    return f;
  }
  f.deterministic_delay_s = profile_.delay_for_send_time(send_time_s);
  f.delay_s = std::max(0.0, f.deterministic_delay_s + f.jitter_s);
  f.duplicated = duplicated;
  return f;
}

double LinkDirection::delay_bound_s() const noexcept {
  const JitterConfig& j = config_.jitter;
  double jitter = 0.0;
  switch (j.distribution) {
    case JitterDistribution::kNone:
      break;
    case JitterDistribution::kUniform:
      jitter = j.mean_s + 0.5 * j.width_s;
      break;
    case JitterDistribution::kNormal:
      jitter = j.mean_s + 4.75 * j.std_s;  // the 1 - 1e-6 quantile
      break;
    case JitterDistribution::kPareto:
      jitter = j.scale_s * std::pow(1e-6, -1.0 / j.shape);
      break;
  }
  return profile_.max_delay_s() + std::max(0.0, jitter) + config_.duplicate.delay_s;
}

std::size_t recommended_capacity(const LinkDirection& direction, double sample_time_s) {
  const double samples = std::ceil(direction.delay_bound_s() / sample_time_s);
  const double n = 2.0 * std::min(samples, 1e7) + 64.0;
  return static_cast<std::size_t>(std::min(n, static_cast<double>(1u << 20)));
}

}  // namespace amb::link
