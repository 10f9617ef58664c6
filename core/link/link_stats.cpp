#include "core/link/link_stats.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace amb::link {

namespace {
constexpr std::int64_t kSubBuckets = std::int64_t{1} << DelayHistogram::kSubBucketBits;  // 128
constexpr std::int64_t kMaxValue = (std::int64_t{1} << (DelayHistogram::kMaxExponent + 1)) - 1;
}  // namespace

std::size_t DelayHistogram::bucket_count() noexcept {
  return static_cast<std::size_t>(kSubBuckets * (kMaxExponent - kSubBucketBits + 2));
}

std::size_t DelayHistogram::bucket_of(std::int64_t value_ns) noexcept {
  const std::int64_t v = std::clamp<std::int64_t>(value_ns, 0, kMaxValue);
  if (v < kSubBuckets) return static_cast<std::size_t>(v);
  const int e = std::bit_width(static_cast<std::uint64_t>(v)) - 1;  // 2^e <= v < 2^(e+1), e >= 7
  const int shift = e - kSubBucketBits;
  const std::int64_t sub = (v >> shift) - kSubBuckets;  // 0 .. 127
  return static_cast<std::size_t>(kSubBuckets * (shift + 1) + sub);
}

std::int64_t DelayHistogram::bucket_low_ns(std::size_t bucket) noexcept {
  const auto b = static_cast<std::int64_t>(bucket);
  if (b < kSubBuckets) return b;
  const std::int64_t shift = b / kSubBuckets - 1;
  const std::int64_t sub = b % kSubBuckets;
  return (kSubBuckets + sub) << shift;
}

std::int64_t DelayHistogram::bucket_high_ns(std::size_t bucket) noexcept {
  const auto b = static_cast<std::int64_t>(bucket);
  if (b < kSubBuckets) return b + 1;
  const std::int64_t shift = b / kSubBuckets - 1;
  return bucket_low_ns(bucket) + (std::int64_t{1} << shift);
}

DelayHistogram::DelayHistogram() : buckets_(bucket_count(), 0) {}

void DelayHistogram::record(std::int64_t delay_ns) noexcept {
  const std::int64_t v = std::max<std::int64_t>(delay_ns, 0);
  ++buckets_[bucket_of(v)];
  if (count_ == 0) {
    min_ns_ = max_ns_ = v;
  } else {
    min_ns_ = std::min(min_ns_, v);
    max_ns_ = std::max(max_ns_, v);
  }
  ++count_;
  sum_ns_ += static_cast<double>(v);
}

void DelayHistogram::reset() noexcept {
  std::fill(buckets_.begin(), buckets_.end(), 0);
  count_ = 0;
  min_ns_ = max_ns_ = 0;
  sum_ns_ = 0.0;
}

std::int64_t DelayHistogram::quantile_ns(double q) const noexcept {
  if (count_ == 0) return 0;
  // Nearest rank: the smallest value with at least ceil(q * n) samples at or below it.
  const double clamped = std::clamp(q, 0.0, 1.0);
  const auto rank = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(clamped * count_)));
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < buckets_.size(); ++b) {
    seen += buckets_[b];
    if (seen >= rank) {
      const std::int64_t mid = (bucket_low_ns(b) + bucket_high_ns(b) - 1) / 2;
      return std::clamp(mid, min_ns_, max_ns_);
    }
  }
  return max_ns_;
}

void DirectionStats::on_forwarded(std::int64_t delay_ns) noexcept {
  ++counts_.forwarded;
  run_.record(delay_ns);
  window_.record(delay_ns);
}

StatsSnapshot DirectionStats::snapshot(bool reset_window) noexcept {
  constexpr double kS = 1e-9;
  StatsSnapshot s;
  static_cast<LinkCounters&>(s) = counts_;
  s.dropped = counts_.dropped_outage + counts_.dropped_loss + counts_.dropped_overflow;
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
