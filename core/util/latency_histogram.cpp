#include "core/util/latency_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace amb {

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
