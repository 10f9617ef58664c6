#include "core/link/wake_pacer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace amb::link {

namespace {

constexpr double kGapWeight = 1.0 / 32.0;  // EWMA weight of one new gap between releases
constexpr std::size_t kMinGaps = 8;        // before the spin budget applies

}  // namespace

WakePacer::WakePacer(const Options& options) : o_(options) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("WakePacer: " + what); };
  if (!(o_.quantile > 0.0 && o_.quantile <= 1.0))
    bad("quantile = " + std::to_string(o_.quantile) + ": must be in (0, 1]");
  if (o_.margin_ns < 0) bad("margin_ns = " + std::to_string(o_.margin_ns) + ": must be >= 0");
  if (o_.min_lead_ns < 0 || o_.max_lead_ns < o_.min_lead_ns)
    bad("min_lead_ns = " + std::to_string(o_.min_lead_ns) +
        ", max_lead_ns = " + std::to_string(o_.max_lead_ns) + ": need 0 <= min_lead_ns <= max_lead_ns");
  if (!(o_.spin_budget > 0.0 && o_.spin_budget <= 1.0))
    bad("spin_budget = " + std::to_string(o_.spin_budget) + ": must be in (0, 1]");
  update_lead();
}

void WakePacer::on_timed_wake(std::int64_t requested_ns, std::int64_t woke_ns) noexcept {
  ring_[next_] = std::max<std::int64_t>(0, woke_ns - requested_ns);
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
  if (++since_update_ >= kUpdateEvery || count_ == kMinSamples) {
    update_quantile();
    update_lead();
  }
}

void WakePacer::on_release(std::int64_t release_ns) noexcept {
  if (have_release_ && release_ns >= last_release_ns_) {
    const double gap = static_cast<double>(release_ns - last_release_ns_);
    gap_ns_ = gaps_seen_ == 0 ? gap : gap_ns_ + kGapWeight * (gap - gap_ns_);
    ++gaps_seen_;
    if (gaps_seen_ == kMinGaps || gaps_seen_ % kUpdateEvery == 0) update_lead();
  }
  last_release_ns_ = release_ns;
  have_release_ = true;
}

void WakePacer::update_quantile() noexcept {
  since_update_ = 0;
  if (count_ < kMinSamples) return;
  std::copy_n(ring_.begin(), count_, scratch_.begin());
  // The smallest latency that at least `quantile` of the window do not exceed.
  const auto rank = static_cast<std::size_t>(std::ceil(o_.quantile * static_cast<double>(count_)));
  const auto k = static_cast<std::ptrdiff_t>(std::clamp<std::size_t>(rank, 1, count_) - 1);
  std::nth_element(scratch_.begin(), scratch_.begin() + k,
                   scratch_.begin() + static_cast<std::ptrdiff_t>(count_));
  quantile_ns_ = scratch_[static_cast<std::size_t>(k)];
}

void WakePacer::update_lead() noexcept {
  std::int64_t lead = count_ >= kMinSamples ? quantile_ns_ + o_.margin_ns : o_.initial_lead_ns;
  std::int64_t cap = o_.max_lead_ns;
  if (gaps_seen_ >= kMinGaps) cap = std::min<std::int64_t>(cap, std::llround(o_.spin_budget * gap_ns_));
  lead_ns_ = std::clamp(lead, o_.min_lead_ns, std::max(o_.min_lead_ns, cap));
}

}  // namespace amb::link
