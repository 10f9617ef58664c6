// The 1 Hz status line: accumulator and formatter.
#include "core/monitor/live_status.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/support/alloc_counter.hpp"

namespace amb::monitor {
namespace {

TEST(LiveMetrics, OneSecondOfSamplesGivesLevelsZoneDelayAndRate) {
  LiveMetrics live({"NDEX", "NDEY", "DEX", "DEY"}, 250e-6);
  const double w = 6000.0 * 2.0 * 3.14159265358979 / 60.0;
  amb::test::AllocationCounter counter;
  for (int i = 0; i < 12000; ++i) {
    const double t = i / 12000.0;
    // NDE orbit 80 um (0.32 Cmin: zone B), DE 10 um.
    const double x[4] = {80e-6 * std::cos(w * t), 80e-6 * std::sin(w * t), 10e-6 * std::cos(w * t),
                         10e-6 * std::sin(w * t)};
    live.add(t, x, w, i == 5000 ? 0.9e-3 : 0.667e-3);
  }
  const StatusSnapshot s = live.snapshot(1.0);
  live.reset_interval();
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_NEAR(s.speed_rpm, 6000.0, 1e-6);
  EXPECT_NEAR(s.vib_0pk[0], 80e-6, 1e-9);
  EXPECT_NEAR(s.vib_pkpk[3], 20e-6, 1e-8);
  ASSERT_TRUE(s.has_zone);
  EXPECT_EQ(s.zone, Zone::kB);
  EXPECT_DOUBLE_EQ(s.link_delay_last_s, 0.667e-3);
  EXPECT_DOUBLE_EQ(s.link_delay_max_s, 0.9e-3);
  EXPECT_DOUBLE_EQ(s.samples_per_s, 12000.0);
  EXPECT_FALSE(s.nan_seen);
  EXPECT_EQ(live.snapshot(1.0).samples, 0u);

  const std::string line = format_status_line(s, {"NDEX", "NDEY", "DEX", "DEY"});
  EXPECT_NE(line.find("6000 rpm"), std::string::npos) << line;
  EXPECT_NE(line.find("NDEX 80.0"), std::string::npos) << line;
  EXPECT_NE(line.find("DEY 10.0"), std::string::npos) << line;
  EXPECT_NE(line.find("ISO B"), std::string::npos) << line;
  EXPECT_NE(line.find("link 0.667 ms (max 0.900)"), std::string::npos) << line;
  EXPECT_NE(line.find("12000 samples/s"), std::string::npos) << line;
}

TEST(LiveMetrics, BeamInMilliradiansWithoutClearanceAndNaN) {
  LiveMetrics live({"THETA"}, 0.0);
  const double x1[1] = {0.002};
  const double x2[1] = {std::nan("")};
  live.add(0.1, x1, 0.0, std::nan(""));
  live.add(0.2, x2, 0.0, std::nan(""));
  const StatusSnapshot s = live.snapshot(0.5);
  EXPECT_FALSE(s.has_zone);
  EXPECT_TRUE(s.nan_seen);
  const std::string line = format_status_line(s, {"THETA"}, "rad");
  EXPECT_NE(line.find("0-pk mrad THETA 2.0"), std::string::npos) << line;
  EXPECT_NE(line.find("ISO -"), std::string::npos) << line;
  EXPECT_NE(line.find("4 samples/s"), std::string::npos) << line;
  EXPECT_NE(line.find("NaN"), std::string::npos) << line;
}

}  // namespace
}  // namespace amb::monitor
