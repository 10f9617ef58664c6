// The lockstep cable shared by amb-link and amb-sim: with a constant delay every rig step j >= L gets the
// command computed from sample j - L (L = up + down + 1 samples) and earlier steps get none; the rig may run
// L steps ahead of the shore; lost commands are held, never deadlock; a seed replays exactly; and the
// real-time methods do not allocate.
#include "core/link/lockstep_link.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "tests/support/alloc_counter.hpp"

namespace amb::link {
namespace {

constexpr double kTs = 1.0 / 2000.0;

// uplink 1 ms = 2 samples, downlink 1.5 ms = 3 samples.
link::LinkConfig constant_delay_config(const std::string& extra = "") {
  const toml::table t =
      toml::parse("seed = 7\n[uplink]\ndelay_s = 1.0e-3\n[downlink]\ndelay_s = 1.5e-3\n" + extra);
  return link::parse_link_config(&t, kTs);
}

constexpr int kUp = 2, kDown = 3, kLoop = kUp + kDown + 1;

// The command the shore computes from sample f: its own index, so the rig can tell where it came from.
ChannelVector command_from(std::int64_t f) {
  ChannelVector c;
  c.size = 1;
  c[0] = static_cast<double>(f);
  return c;
}

// One lockstep step as amb-sim does it: the sensor sample goes up, the shore answers it, the rig pops.
bool sim_step(LockstepLink& link, std::int64_t k, RigCommand& rc) {
  const HopFate up = link.on_sensor(k);
  if (up.delivered) link.on_command(k, command_from(k), 0);
  return link.next_rig_command(rc);
}

TEST(LockstepLink, ConstantDelayAppliesTheCommandFromSampleJMinusL) {
  LockstepLink link(constant_delay_config(), kTs, kLoop, 1);
  EXPECT_EQ(link.uplink().nominal().steps, kUp);
  EXPECT_EQ(link.downlink().nominal().steps, kDown);
  RigCommand rc;
  for (std::int64_t j = 0; j < 5000; ++j) {
    ASSERT_TRUE(sim_step(link, j, rc)) << j;
    ASSERT_EQ(rc.apply_step, j);
    ASSERT_EQ(rc.command_V.size, 1u);
    if (j < kLoop) {
      ASSERT_EQ(rc.from_step, -1) << j;
      ASSERT_EQ(rc.command_V[0], 0.0) << j;
      ASSERT_TRUE(rc.held) << j;
    } else {
      ASSERT_EQ(rc.from_step, j - kLoop) << j;
      ASSERT_EQ(rc.command_V[0], static_cast<double>(j - kLoop)) << j;
      ASSERT_FALSE(rc.held) << j;
      ASSERT_EQ(rc.link_delay_ns, 1500000) << j;
    }
  }
}

TEST(LockstepLink, TheRigRunsUpToLStepsAheadOfTheShore) {
  LockstepLink link(constant_delay_config(), kTs, kLoop, 1);
  RigCommand rc;
  // Nothing from the shore yet: steps 0 .. L-1 resolve (no command can be due there), step L does not.
  for (std::int64_t j = 0; j < kLoop; ++j) {
    ASSERT_TRUE(link.next_rig_command(rc)) << j;
    EXPECT_EQ(rc.apply_step, j);
    EXPECT_EQ(rc.from_step, -1);
  }
  EXPECT_FALSE(link.next_rig_command(rc));
  // Samples 0..9 go up and are answered: steps up to 9 + L resolve, the one after waits again.
  for (std::int64_t f = 0; f < 10; ++f) {
    ASSERT_TRUE(link.on_sensor(f).delivered);
    link.on_command(f, command_from(f), 0);
  }
  std::int64_t last = -1;
  while (link.next_rig_command(rc)) {
    last = rc.apply_step;
    EXPECT_EQ(rc.from_step, rc.apply_step - kLoop);
  }
  EXPECT_EQ(last, 9 + kLoop);
  // A sample that has gone up but is not answered yet holds the rig back as well.
  ASSERT_TRUE(link.on_sensor(10).delivered);
  EXPECT_FALSE(link.next_rig_command(rc));
  link.on_command(10, command_from(10), 0);
  ASSERT_TRUE(link.next_rig_command(rc));
  EXPECT_EQ(rc.apply_step, 10 + kLoop);
  EXPECT_EQ(rc.from_step, 10);
}

struct Replay {
  std::vector<std::int64_t> from;
  std::vector<bool> held;
  int lost_up = 0, lost_down = 0;
};

Replay run_lossy(std::uint64_t seed, int steps) {
  link::LinkConfig c = constant_delay_config(
      "[downlink.loss]\nmodel = 'bernoulli'\nprobability = 0.3\n"
      "[uplink.loss]\nmodel = 'bernoulli'\nprobability = 0.1\n");
  c.seed = seed;
  LockstepLink link(c, kTs, kLoop, 1);
  Replay r;
  RigCommand rc;
  for (std::int64_t k = 0; k < steps; ++k) {
    const HopFate up = link.on_sensor(k);
    if (up.delivered) {
      const HopFate dn = link.on_command(k, command_from(k), 0);
      r.lost_down += dn.delivered ? 0 : 1;
    } else {
      ++r.lost_up;
    }
    if (!link.next_rig_command(rc)) {
      ADD_FAILURE() << "deadlock at step " << k;
      break;
    }
    EXPECT_EQ(rc.apply_step, k);
    r.from.push_back(rc.from_step);
    r.held.push_back(rc.held);
  }
  return r;
}

TEST(LockstepLink, LostCommandsAreHeldAndTheLinkNeverDeadlocks) {
  const int steps = 20000;
  const Replay r = run_lossy(11, steps);
  ASSERT_EQ(r.from.size(), static_cast<std::size_t>(steps));
  // About 10 % of the samples lost going up, 30 % of the answers lost coming down.
  EXPECT_NEAR(r.lost_up / static_cast<double>(steps), 0.1, 0.02);
  EXPECT_NEAR(r.lost_down / static_cast<double>(steps - r.lost_up), 0.3, 0.02);
  int held = 0;
  for (int j = 1; j < steps; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    if (r.held[i]) {
      ++held;
      ASSERT_EQ(r.from[i], r.from[i - 1]) << "a held step keeps the previous command, step " << j;
    } else {
      ASSERT_EQ(r.from[i], j - kLoop) << "a fresh command is exactly L samples old, step " << j;
    }
  }
  // Roughly 1 - 0.9 * 0.7 = 37 % of the steps hold.
  EXPECT_NEAR(held / static_cast<double>(steps), 0.37, 0.03);
}

TEST(LockstepLink, TheSameSeedReplaysIdentically) {
  const Replay a = run_lossy(5, 5000), b = run_lossy(5, 5000), c = run_lossy(6, 5000);
  EXPECT_EQ(a.from, b.from);
  EXPECT_EQ(a.held, b.held);
  EXPECT_EQ(a.lost_up, b.lost_up);
  EXPECT_NE(a.from, c.from);
}

TEST(LockstepLink, RealTimeMethodsDoNotAllocate) {
  link::LinkConfig c = constant_delay_config("[downlink.loss]\nmodel = 'bernoulli'\nprobability = 0.2\n");
  LockstepLink link(c, kTs, kLoop, 1);
  RigCommand rc;
  const ChannelVector u = command_from(1);
  bool all_resolved = true;
  amb::test::AllocationCounter counter;
  for (std::int64_t k = 0; k < 20000; ++k) {
    const HopFate up = link.on_sensor(k);
    if (up.delivered) link.on_command(k, u, 0);
    all_resolved = link.next_rig_command(rc) && all_resolved;
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(all_resolved);
}

}  // namespace
}  // namespace amb::link
