// Vibration standards: zone boundaries, the API 617 formula and the crossing events.
#include "core/monitor/standards.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "tests/support/alloc_counter.hpp"

namespace amb::monitor {
namespace {

TEST(Iso14839_2, ZonesJustBelowAndAboveEachBoundary) {
  const double cmin = 250e-6;
  const double eps = 1e-9;
  EXPECT_EQ(iso14839_2_zone(0.0, cmin), Zone::kA);
  EXPECT_EQ(iso14839_2_zone(0.3 * cmin - eps, cmin), Zone::kA);
  EXPECT_EQ(iso14839_2_zone(0.3 * cmin + eps, cmin), Zone::kB);
  EXPECT_EQ(iso14839_2_zone(0.4 * cmin - eps, cmin), Zone::kB);
  EXPECT_EQ(iso14839_2_zone(0.4 * cmin + eps, cmin), Zone::kC);
  EXPECT_EQ(iso14839_2_zone(0.5 * cmin - eps, cmin), Zone::kC);
  EXPECT_EQ(iso14839_2_zone(0.5 * cmin + eps, cmin), Zone::kD);
  EXPECT_EQ(iso14839_2_zone(-0.45 * cmin, cmin), Zone::kC);  // magnitude
  EXPECT_EQ(iso14839_2_zone(std::nan(""), cmin), Zone::kD);
  EXPECT_THROW(iso14839_2_zone(1e-6, 0.0), std::invalid_argument);
  EXPECT_STREQ(zone_name(Zone::kC), "C");
}

TEST(Iso14839_3, ZonesOfThePeakSensitivity) {
  EXPECT_EQ(iso14839_3_zone(6.0), Zone::kA);
  EXPECT_EQ(iso14839_3_zone(9.49), Zone::kA);
  EXPECT_EQ(iso14839_3_zone(9.51), Zone::kB);
  EXPECT_EQ(iso14839_3_zone(11.99), Zone::kB);
  EXPECT_EQ(iso14839_3_zone(12.01), Zone::kC);
  EXPECT_EQ(iso14839_3_zone(13.99), Zone::kC);
  EXPECT_EQ(iso14839_3_zone(14.01), Zone::kD);
}

TEST(Api617, LimitFormula) {
  // A = min(25.4, 25.4 sqrt(12000 / N)) um.
  EXPECT_NEAR(api617_limit_m(3000.0), 25.4e-6, 1e-15);  // 50.8 capped
  EXPECT_NEAR(api617_limit_m(6000.0), 25.4e-6, 1e-15);  // 35.9 capped
  EXPECT_NEAR(api617_limit_m(12000.0), 25.4e-6, 1e-15);
  EXPECT_NEAR(api617_limit_m(20000.0), 25.4e-6 * std::sqrt(0.6), 1e-15);  // 19.675 um
  EXPECT_NEAR(api617_limit_m(20000.0), 19.675e-6, 1e-9);
  EXPECT_NEAR(api617_limit_m(0.0), 25.4e-6, 1e-15);
  EXPECT_NEAR(api617_limit_m(1e-9), 25.4e-6, 1e-15);
  EXPECT_DOUBLE_EQ(kVibrationLimit0pk_m, 75e-6);
}

std::vector<std::string> kinds(const std::vector<EventRecord>& ev) {
  std::vector<std::string> k;
  for (const auto& e : ev) k.emplace_back(e.kind_view());
  return k;
}

TEST(StandardsMonitor, ReportsEachCrossingWithItsTime) {
  const double fs = 12000.0;
  const double cmin = 250e-6;
  StandardsMonitor m({"NDEX", "NDEY", "DEX", "DEY"}, cmin, "m", fs, 0.1);
  std::vector<EventRecord> events;
  const double w = 6000.0 * 2.0 * 3.14159265358979 / 60.0;
  // 0.5 s at 10 um circular orbit (zone A, pk-pk 20 um < 25.4 um), then the NDE orbit grows to 90 um
  // (0.36 Cmin: zone B; pk-pk 180 um > API limit; 0-pk > 75 um) at t = 0.5 s.
  for (int i = 0; i < 12000; ++i) {
    const double t = i / fs;
    const double r = t < 0.5 ? 10e-6 : 90e-6;
    const double x[4] = {r * std::cos(w * t), r * std::sin(w * t), 10e-6 * std::cos(w * t),
                         10e-6 * std::sin(w * t)};
    for (const auto& e : m.update(t, static_cast<std::uint64_t>(i), x, w)) events.push_back(e);
  }
  const auto k = kinds(events);
  ASSERT_GE(events.size(), 3u) << "events: " << k.size();
  EXPECT_EQ(k[0], "iso14839_2_zone");
  EXPECT_NEAR(events[0].time_s, 0.5, 1.0 / fs + 1e-12);
  EXPECT_NE(events[0].text_view().find("zone B"), std::string_view::npos);
  EXPECT_NE(std::find(k.begin(), k.end(), "api617_exceeded"), k.end());
  EXPECT_NE(std::find(k.begin(), k.end(), "vib_0pk_exceeded"), k.end());
  for (const auto& e : events) EXPECT_NEAR(e.time_s, 0.5, 0.01) << e.kind_view();
  EXPECT_EQ(m.worst_zone(), Zone::kB);
  EXPECT_TRUE(m.api617_ever_exceeded());
}

TEST(StandardsMonitor, UpdateDoesNotAllocate) {
  StandardsMonitor m({"NDEX", "NDEY", "DEX", "DEY"}, 250e-6, "m", 12000.0);
  amb::test::AllocationCounter counter;
  std::size_t n = 0;
  for (int i = 0; i < 5000; ++i) {
    const double a = (i % 100) * 2e-6;  // crosses every zone and limit repeatedly
    const double x[4] = {a, -a, a, 0.0};
    n += m.update(i / 12000.0, static_cast<std::uint64_t>(i), x, 600.0).size();
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(n, 0u);
}

}  // namespace
}  // namespace amb::monitor
