// Records from DDS-like samples (accessors as fastddsgen generates them; the generated types themselves
// are checked by the monitor process that uses these templates).
#include "core/monitor/from_dds.hpp"

#include <gtest/gtest.h>

#include "tests/support/alloc_counter.hpp"

namespace amb::monitor {
namespace {

struct FakeSensorSample {
  std::uint32_t rig_id() const { return 3; }
  std::uint64_t step() const { return 42; }
  std::int64_t stamp_ns() const { return 3500000; }
  std::uint32_t channel_count() const { return 4; }
  const std::array<double, 8>& sensor_V() const { return v; }
  double speed_rad_s() const { return 628.3; }
  double rotor_angle_rad() const { return 1.25; }
  std::uint32_t status_flags() const { return 2; }
  std::int64_t link_delay_ns() const { return 333333; }
  std::int64_t link_release_ns() const { return 99; }
  std::array<double, 8> v{0.1, 0.2, 0.3, 0.4};
};

struct FakeLinkSampleEvent {
  std::uint32_t rig_id() const { return 3; }
  std::uint32_t direction() const { return 1; }
  std::uint64_t step() const { return 41; }
  std::int64_t delay_ns() const { return 250000; }
  bool dropped() const { return false; }
  bool duplicated() const { return true; }
};

TEST(FromDds, SensorAndLinkSampleFieldsAreCopiedWithoutAllocation) {
  const FakeSensorSample s;
  const FakeLinkSampleEvent e;
  amb::test::AllocationCounter counter;
  const SensorRecord r = to_sensor_record(s);
  const LinkSampleRecord l = to_link_sample_record(e);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(r.rig_id, 3u);
  EXPECT_EQ(r.step, 42u);
  EXPECT_EQ(r.stamp_ns, 3500000);
  EXPECT_EQ(r.channel_count, 4u);
  EXPECT_EQ(r.sensor_V, s.v);
  EXPECT_DOUBLE_EQ(r.speed_rad_s, 628.3);
  EXPECT_DOUBLE_EQ(r.rotor_angle_rad, 1.25);
  EXPECT_EQ(r.status_flags, 2u);
  EXPECT_EQ(r.link_delay_ns, 333333);
  EXPECT_EQ(r.link_release_ns, 99);
  EXPECT_EQ(l.direction, 1u);
  EXPECT_EQ(l.step, 41u);
  EXPECT_EQ(l.delay_ns, 250000);
  EXPECT_EQ(l.dropped, 0);
  EXPECT_EQ(l.duplicated, 1);
}

TEST(Records, EventTextIsTruncatedAndTerminated) {
  const std::string long_kind(100, 'k');
  const EventRecord e = make_event(1.5, 18000, long_kind, 2.0, "text");
  EXPECT_EQ(e.kind_view().size(), kEventKindSize - 1);
  EXPECT_EQ(e.kind.back(), '\0');
  EXPECT_EQ(e.text_view(), "text");
  EXPECT_DOUBLE_EQ(e.time_s, 1.5);
  EXPECT_EQ(e.step, 18000u);
}

}  // namespace
}  // namespace amb::monitor
