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

}  // namespace amb::linkemu
