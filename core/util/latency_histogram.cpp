#include "core/util/latency_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace amb {

std::int64_t LatencyHistogram::quantile_ns(double q) const noexcept {
  if (count_ == 0) return 0;
  if (!(q < 1.0)) return max_ns_;
  const double target = std::max(1.0, std::ceil(std::max(0.0, q) * static_cast<double>(count_)));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < kBins; ++i) {
    seen += bins_[i];
    if (static_cast<double>(seen) >= target) {
      const std::uint64_t upper = i + 1 < kBins ? lower_ns(i + 1) - 1 : static_cast<std::uint64_t>(max_ns_);
      return std::min(static_cast<std::int64_t>(upper), max_ns_);
    }
  }
  return max_ns_;
}

LoopTimingSummary summarize(const LoopTimingHistograms& h) noexcept {
  LoopTimingSummary s;
  s.iterations = h.iterations;
  s.behind_schedule = h.behind_schedule;
  auto sec = [](std::int64_t ns) { return 1e-9 * static_cast<double>(ns); };
  s.wake_p50_s = sec(h.wake.quantile_ns(0.5));
  s.wake_p99_s = sec(h.wake.quantile_ns(0.99));
  s.wake_p999_s = sec(h.wake.quantile_ns(0.999));
  s.wake_max_s = sec(h.wake.max_ns());
  s.cost_p50_s = sec(h.cost.quantile_ns(0.5));
  s.cost_p99_s = sec(h.cost.quantile_ns(0.99));
  s.cost_p999_s = sec(h.cost.quantile_ns(0.999));
  s.cost_max_s = sec(h.cost.max_ns());
  return s;
}

}  // namespace amb
