// The library as amb-link uses it: a [link] table in, channels and the loop delay out.
#include "core/link/link.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace amb::link {
namespace {

constexpr double kTs = 1.0 / 12000.0;

// The example given to the lead for configs/experiments.
constexpr const char* kExample = R"(
[link]
seed = 1

[link.uplink]
cable_length_km = 66.0
velocity_factor = 0.66

[link.uplink.jitter]
distribution = "normal"
std_s = 2e-6
correlation = 0.3
order = "keep"

[link.uplink.loss]
model = "gilbert_elliott"
p_good_to_bad = 0.001
p_bad_to_good = 0.5

[link.downlink]
cable_length_km = 66.0
velocity_factor = 0.66
outages = [{start_s = 0.5, end_s = 0.52}]

[link.downlink.profile]
kind = "sine"
amplitude_s = 2e-5
frequency_hz = 1.0
offset_s = 2e-5
)";

TEST(Link, ExampleConfigGivesEightSamplesOfCable) {
  const toml::table root = toml::parse(kExample);
  const LinkConfig cfg = parse_link_config(root["link"].as_table(), kTs);
  const LoopDelay d = loop_delay(cfg);
  EXPECT_EQ(d.link_nominal_steps, 8);
  EXPECT_EQ(d.loop_steps, 9);
  EXPECT_NEAR(d.link_nominal_s, 2 * 66e3 / (0.66 * kSpeedOfLight_m_s), 1e-15);
  EXPECT_NEAR(d.link_max_s, d.link_nominal_s + 4e-5, 1e-15);
  EXPECT_EQ(d.link_max_steps, 8);  // 40 us more is still 8 samples

  LockstepChannel up = make_lockstep_channel(cfg, Direction::kUplink);
  LockstepChannel down = make_lockstep_channel(cfg, Direction::kDownlink);
  std::int64_t lost_down = 0;
  for (std::int64_t k = 0; k < 12000; ++k) {
    const LockstepDelivery u = up.deliver(k);
    if (u.delivered()) {
      ASSERT_EQ(u.delay_steps, 4);  // 2 us of jitter never moves a whole sample
    }
    lost_down += !down.deliver(k).delivered();
  }
  EXPECT_EQ(lost_down, 240);  // 20 ms of outage at 12 kHz

  auto rt = make_realtime_channel<std::uint64_t>(cfg, Direction::kUplink);
  EXPECT_EQ(rt.capacity(), recommended_capacity(make_direction(cfg, Direction::kUplink), kTs));
}

}  // namespace
}  // namespace amb::link
