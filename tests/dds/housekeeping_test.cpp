// dds::Housekeeping: ticks at its period on its own thread, once more when stopped, and a slow tick never
// holds up the thread that owns it.
#include "core/dds/housekeeping.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

namespace amb::dds {
namespace {

using namespace std::chrono_literals;

TEST(Housekeeping, TicksAtItsPeriodAndOnceMoreOnStop) {
  std::atomic<int> ticks{0};
  std::thread::id tick_thread;
  Housekeeping hk(20ms, [&] {
    tick_thread = std::this_thread::get_id();
    ticks.fetch_add(1);
  });
  hk.start();
  std::this_thread::sleep_for(210ms);
  const int running = ticks.load();
  hk.stop();
  EXPECT_GE(running, 5);  // ~10 at 20 ms; a loaded host may skip some
  EXPECT_LE(running, 11);
  EXPECT_EQ(ticks.load(), running + 1);  // the final tick
  EXPECT_NE(tick_thread, std::this_thread::get_id());
  hk.stop();  // twice is harmless
  EXPECT_EQ(ticks.load(), running + 1);
}

TEST(Housekeeping, ASlowTickDoesNotHoldUpTheOwner) {
  Housekeeping hk(1ms, [] { std::this_thread::sleep_for(50ms); });
  hk.start();
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t spins = 0;
  while (std::chrono::steady_clock::now() - t0 < 120ms) ++spins;  // the owner keeps running meanwhile
  EXPECT_GT(spins, 1000u);
  hk.stop();
  EXPECT_GE(hk.ticks(), 2u);
}

}  // namespace
}  // namespace amb::dds
