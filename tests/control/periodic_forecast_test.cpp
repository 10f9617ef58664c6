// The periodic forecast (core/control/periodic_forecast.hpp): commands periodic in the revolution are
// forecast from the revolution before, to the accuracy of the interpolation, where holding the last one
// is off by the 1X's own swing; nothing is forecast without the history it needs; no allocation.
#include "core/control/periodic_forecast.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include "tests/support/alloc_counter.hpp"

namespace amb::control {
namespace {

constexpr double kTs = 1.0 / 6000.0;
constexpr int kSteps = 32;

/// A bias and a 1X and 2X ripple at speed w (rad/s), per channel with its own phase: what a rotor held
/// against its unbalance is commanded.
ChannelVector command_at(std::int64_t k, double w) {
  ChannelVector u;
  u.size = 2;
  const double th = w * kTs * static_cast<double>(k);
  u[0] = 0.5 + 0.03 * std::cos(th) + 0.004 * std::cos(2 * th + 0.3);
  u[1] = 0.6 + 0.03 * std::sin(th) - 0.002 * std::sin(2 * th);
  return u;
}

TEST(PeriodicForecast, RepeatsTheRevolutionBeforeWhereAHoldDrifts) {
  const double w = 2 * std::numbers::pi * 4123.0 / 60.0;  // 4123 rpm: 87.3 samples a revolution
  PeriodicForecast f(2, 1024, kTs, 10.0);
  std::int64_t k = 0;
  for (; k < 400; ++k) f.record(k, command_at(k, w));
  const std::int64_t now = k - 1;
  std::array<double, 2 * kSteps> out{};
  ASSERT_EQ(f.forecast(now, w, kSteps, out), kSteps);
  double worst = 0.0, hold = 0.0;
  for (int i = 1; i <= kSteps; ++i) {
    const ChannelVector truth = command_at(now + i, w), last = command_at(now, w);
    for (std::size_t c = 0; c < 2; ++c) {
      worst = std::max(worst, std::abs(out[static_cast<std::size_t>(i - 1) * 2 + c] - truth[c]));
      hold = std::max(hold, std::abs(last[c] - truth[c]));
    }
  }
  std::printf("periodic forecast over %d samples: worst error %.3g V, a hold's %.3g V\n", kSteps, worst, hold);
  EXPECT_GT(hold, 0.02);
  EXPECT_LT(worst, 0.02 * hold) << "only the interpolation between samples may differ";
}

TEST(PeriodicForecast, GivesNothingWithoutTheRevolutionItNeeds) {
  const double w = 2 * std::numbers::pi * 4000.0 / 60.0;  // 90 samples a revolution
  PeriodicForecast f(2, 1024, kTs, 10.0);
  std::array<double, 2 * kSteps> out{};
  for (std::int64_t k = 0; k < 60; ++k) f.record(k, command_at(k, w));
  EXPECT_EQ(f.forecast(59, w, kSteps, out), 0) << "less than a revolution recorded";
  for (std::int64_t k = 60; k < 300; ++k)
    if (k != 250) f.record(k, command_at(k, w));  // sample 250 answered blind: no command
  EXPECT_EQ(f.forecast(299, w, kSteps, out), kSteps);
  EXPECT_EQ(f.forecast(299 + 90, w, kSteps, out), 0) << "the present command was not recorded";
  for (std::int64_t k = 300; k < 345; ++k) f.record(k, command_at(k, w));
  EXPECT_EQ(f.forecast(330, w, kSteps, out), 0) << "the revolution before has a gap (sample 250)";
  EXPECT_EQ(f.forecast(344, w, kSteps, out), kSteps) << "samples 254-286 are all there";
  ChannelVector broken = command_at(345, w);
  broken[1] = std::nan("");  // a broken controller's command ([fault.command])
  f.record(345, broken);
  for (std::int64_t k = 346; k < 440; ++k) f.record(k, command_at(k, w));
  EXPECT_EQ(f.forecast(345, w, kSteps, out), 0) << "the present command is not finite";
  EXPECT_EQ(f.forecast(420, w, kSteps, out), 0) << "the revolution before holds a NaN (sample 345)";
  EXPECT_EQ(f.forecast(299, 0.0, kSteps, out), 0) << "standing still";
  EXPECT_EQ(f.forecast(299, 2 * std::numbers::pi * 2000.0 / kTs / kSteps / 1000.0, kSteps, out), 0)
      << "a revolution shorter than the horizon";
  EXPECT_EQ(f.forecast(299, 2 * std::numbers::pi * 100.0 / 60.0, kSteps, out), 0)
      << "a revolution longer than the history (3600 samples at 100 rpm)";
  EXPECT_EQ(f.forecast(299, std::nan(""), kSteps, out), 0);
}

TEST(PeriodicForecast, BoundsWhatItGivesAndDoesNotAllocate) {
  const double w = 2 * std::numbers::pi * 4000.0 / 60.0;
  PeriodicForecast f(2, 1024, kTs, 0.55);  // a limit below the commands' peaks
  std::array<double, 2 * kSteps> out{};
  test::AllocationCounter counter;
  int given = 0;
  for (std::int64_t k = 0; k < 2000; ++k) {
    f.record(k, command_at(k, w));
    given += f.forecast(k, w, kSteps, out) > 0 ? 1 : 0;
    for (double v : out) ASSERT_LE(std::abs(v), 0.55);
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(given, 1800);
}

}  // namespace
}  // namespace amb::control
