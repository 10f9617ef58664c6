// summary.json's safety section counts the watchdog's episodes as the rig does: with a forecast of F steps
// ([realtime] forecast_steps) a stall within it is no episode, but commands that keep coming late, whose
// forecasts the rig could go on playing, are one once the rig has gone F + (threshold - L) steps without
// its designed command; and a trip the ages do not show (a command with a shorter forecast) is one too.
#include "core/monitor/safety_summary.hpp"

#include <gtest/gtest.h>

#include "core/monitor/sample_log.hpp"
#include "tests/monitor/test_files.hpp"

namespace amb::monitor {
namespace {

constexpr std::int64_t kLoop = 16, kThreshold = 19, kForecast = 32;

/// Step k on time (its command from k - L) unless it falls in [stall, stall + n): then the newest command
/// received is `lag` steps older than designed and none is on time; rig_mode is 1 over [fb0, fb1).
struct Segment {
  std::int64_t from, to, lag;
};

SafetySummary summarize(const std::vector<Segment>& stalls, std::int64_t fb0, std::int64_t fb1,
                        std::int64_t forecast) {
  const auto dir = test::temp_dir("safety_summary");
  const std::string path = (dir / "log.h5").string();
  LogMetadata m;
  m.name = "synthetic";
  m.rig = "rotor";
  m.mode = "realtime";
  m.sample_rate_hz = 6000.0;
  m.duration_s = 1.0;
  m.loop_steps = kLoop;
  m.cable_loop_steps = 4;
  m.jitter_budget_steps = kLoop - 4;
  m.watchdog_steps = kThreshold;
  m.forecast_steps = forecast;
  m.fallback = true;
  m.expected_steps = 6000;
  m.channel_names = {"NDEX", "NDEY", "DEX", "DEY"};
  {
    SampleLogWriter w(path, m);
    for (std::int64_t k = 0; k < 6000; ++k) {
      TruthRecord t;
      t.step = static_cast<std::uint64_t>(k);
      t.time_s = static_cast<double>(k) / 6000.0;
      t.channel_count = 4;
      std::int64_t lag = 0;
      bool stalled = false;
      for (const Segment& s : stalls)
        if (k >= s.from && k < s.to) {
          stalled = true;
          lag = s.lag < 0 ? k - s.from + 1 : s.lag;  // lag < 0: a clean stall, the age grows by one a step
        }
      if (k >= kLoop) {
        t.newest_from_step = static_cast<std::uint64_t>(k - kLoop - lag);
        t.applied_from_step = t.newest_from_step;
        t.applied_apply_step = stalled ? static_cast<std::uint64_t>(k - lag) : static_cast<std::uint64_t>(k);
      }
      t.rig_mode = k >= fb0 && k < fb1 ? 1 : 0;
      w.append(t);
    }
  }
  SampleLogReader r(path);
  auto s = summarize_safety(r, r.metadata());
  std::filesystem::remove_all(dir);
  EXPECT_TRUE(s.has_value());
  return s ? *s : SafetySummary{};
}

TEST(SafetySummary, AStallWithinTheForecastIsNoEpisodeAndLateCommandsAre) {
  // A clean stall of 30 steps: ages up to L + 30 = 46, within threshold + F = 51.
  EXPECT_EQ(summarize({{1000, 1030, -1}}, -1, -1, kForecast).watchdog_trips, 0u);
  // Without the forecast the same stall is an episode.
  EXPECT_EQ(summarize({{1000, 1030, -1}}, -1, -1, 0).watchdog_trips, 1u);
  // Commands 10 steps late for 100 steps: ages of L + 10 = 26, within 51, but no designed command for more
  // than F + 3 = 35 steps: one episode, from the 36th such step.
  const SafetySummary late = summarize({{2000, 2100, 10}}, -1, -1, kForecast);
  ASSERT_EQ(late.watchdog_trips, 1u);
  EXPECT_EQ(late.episodes[0].over_step, 2000 + kForecast + (kThreshold - kLoop));
  // A trip with nothing in the ages (the command carried no forecast): still an episode.
  const SafetySummary trip = summarize({}, 3000, 3010, kForecast);
  ASSERT_EQ(trip.watchdog_trips, 1u);
  EXPECT_EQ(trip.episodes[0].trip_step, 3000);
}

}  // namespace
}  // namespace amb::monitor
