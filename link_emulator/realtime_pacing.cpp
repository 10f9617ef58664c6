#include "link_emulator/realtime_pacing.hpp"

#include <errno.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <cstring>

namespace amb::linkemu {

namespace {

std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

}  // namespace

std::string raise_realtime_priority(int priority) noexcept {
  try {
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    sched_param p{};
    p.sched_priority =
        std::clamp(priority, sched_get_priority_min(SCHED_FIFO), sched_get_priority_max(SCHED_FIFO));
    if (sched_setscheduler(0, SCHED_FIFO, &p) == 0)
      return "SCHED_FIFO priority " + std::to_string(p.sched_priority);
    return std::string("SCHED_OTHER (SCHED_FIFO refused: ") + std::strerror(errno) + ")";
  } catch (...) {
    return "unknown";
  }
}

void fine_timer_slack() noexcept { prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL); }

std::string lock_memory() noexcept {
  try {
    if (mlockall(MCL_CURRENT) == 0) return "locked (mlockall MCL_CURRENT)";
    return std::string("not locked (mlockall refused: ") + std::strerror(errno) + ")";
  } catch (...) {
    return "unknown";
  }
}

std::int64_t sleep_until_ns(std::int64_t deadline_ns, std::int64_t spin_ns) noexcept {
  const std::int64_t wake_ns = deadline_ns - std::max<std::int64_t>(0, spin_ns);
  std::int64_t now = now_ns();
  if (wake_ns > now) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(wake_ns / 1'000'000'000LL);
    ts.tv_nsec = static_cast<long>(wake_ns % 1'000'000'000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
  while ((now = now_ns()) < deadline_ns) {
  }
  return now;
}

void HopLatencyEstimator::add(std::int64_t hop_ns) noexcept {
  if (hop_ns < 0 || hop_ns > kMaxHop_ns) return;
  ring_[next_] = hop_ns;
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
  ++since_update_;
  if ((count_ >= 8 && estimate_ns_ == 0) || since_update_ >= 32) update();
}

void HopLatencyEstimator::update() noexcept {
  since_update_ = 0;
  std::copy_n(ring_.begin(), count_, scratch_.begin());
  auto mid = scratch_.begin() + static_cast<std::ptrdiff_t>(count_ / 2);
  std::nth_element(scratch_.begin(), mid, scratch_.begin() + static_cast<std::ptrdiff_t>(count_));
  estimate_ns_ = *mid;
}

bool carries(const CarrierState& c, std::int64_t now_ns, std::int64_t carry_max_interval_ns) noexcept {
  return c.interval_ns > 0 && c.interval_ns <= carry_max_interval_ns &&
         now_ns - c.last_ns <= kCarrierStaleIntervals * c.interval_ns;
}

ReleasePlan plan_release(std::int64_t now_ns, const std::array<CarrierState, 2>& carriers,
                         std::int64_t carry_max_interval_ns, std::int64_t wake_lead_ns) noexcept {
  std::int64_t next_carrier = kNothingDue;
  for (const CarrierState& c : carriers) {
    if (carries(c, now_ns, carry_max_interval_ns))
      next_carrier = std::min(next_carrier, std::max(now_ns, c.last_ns + c.interval_ns));
  }
  if (next_carrier == kNothingDue)
    return ReleasePlan{false, now_ns + std::max<std::int64_t>(0, wake_lead_ns)};
  return ReleasePlan{true, now_ns + (next_carrier - now_ns) / 2};
}

BackstopPlan plan_backstop(std::int64_t now_ns, std::int64_t next_due_ns, std::int64_t next_stats_ns,
                           bool carried, std::int64_t wake_lead_ns, std::int64_t grace_ns) noexcept {
  BackstopPlan p;
  p.carried = carried;
  if (carried) {
    const std::int64_t from = next_due_ns == kNothingDue ? now_ns : std::max(next_due_ns, now_ns);
    p.deadline_ns = std::min(from + grace_ns, next_stats_ns);
    p.post_before_ns = p.deadline_ns - grace_ns;
  } else if (next_due_ns < next_stats_ns) {
    p.deadline_ns = next_due_ns - wake_lead_ns;
    p.post_before_ns = next_due_ns;
  } else {
    p.deadline_ns = p.post_before_ns = next_stats_ns;
  }
  return p;
}

}  // namespace amb::linkemu
