#include "core/link/link_stats.hpp"

namespace amb::link {

void DirectionStats::on_forwarded(std::int64_t delay_ns) noexcept {
  bump(forwarded_);
  run_.record(delay_ns);
  window_.record(delay_ns);
}

LinkCounters DirectionStats::counters() const noexcept {
  LinkCounters c;
  c.received = received_.load();
  c.forwarded = forwarded_.load();
  c.dropped_outage = dropped_outage_.load();
  c.dropped_loss = dropped_loss_.load();
  c.dropped_overflow = dropped_overflow_.load();
  c.duplicated = duplicated_.load();
  c.late = late_.load();
  return c;
}

StatsSnapshot DirectionStats::snapshot(bool reset_window) noexcept {
  constexpr double kS = 1e-9;
  StatsSnapshot s;
  static_cast<LinkCounters&>(s) = counters();
  s.dropped = s.dropped_outage + s.dropped_loss + s.dropped_overflow;
  s.run_count = run_.count();
  s.run_p50_s = kS * static_cast<double>(run_.quantile_ns(0.5));
  s.run_p99_s = kS * static_cast<double>(run_.quantile_ns(0.99));
  s.run_max_s = kS * static_cast<double>(run_.max_ns());
  s.run_mean_s = kS * run_.mean_ns();
  s.window_count = window_.count();
  s.window_p50_s = kS * static_cast<double>(window_.quantile_ns(0.5));
  s.window_p99_s = kS * static_cast<double>(window_.quantile_ns(0.99));
  s.window_max_s = kS * static_cast<double>(window_.max_ns());
  if (reset_window) window_.reset();
  return s;
}

}  // namespace amb::link
