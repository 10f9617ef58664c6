// Lockstep timing: exact whole-sample delays, order policy, outages, duplication, replay by seed,
// statistics counters, and no allocation in deliver().
#include "core/link/lockstep_channel.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "tests/link/link_test_configs.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::link {
namespace {

using test_configs::cable;

constexpr double kTs = 1.0 / 12000.0;

LockstepChannel channel(const DirectionConfig& c, std::uint64_t seed = 1, Direction d = Direction::kUplink) {
  return LockstepChannel(LinkDirection(c, "link.uplink"), seed, d, kTs);
}

TEST(Lockstep, FixedDelayDeliversEveryMessageAtExactlyKPlusSteps) {
  LockstepChannel up = channel(cable(66.0, 0.66));
  EXPECT_EQ(up.nominal().steps, 4);
  for (std::int64_t k = 0; k < 100000; ++k) {
    const LockstepDelivery d = up.deliver(k);
    ASSERT_TRUE(d.delivered());
    ASSERT_EQ(d.delivery_step, k + 4);
    ASSERT_EQ(d.delay_steps, 4);
    ASSERT_DOUBLE_EQ(d.remainder_s, up.nominal().remainder_s);
    ASSERT_FALSE(d.duplicated);
  }
  StatsSnapshot s = up.stats().snapshot(false);
  EXPECT_EQ(s.received, 100000u);
  EXPECT_EQ(s.forwarded, 100000u);
  EXPECT_EQ(s.dropped, 0u);
  EXPECT_DOUBLE_EQ(s.run_p50_s, 1e-9 * std::llround(4 * kTs * 1e9));
  EXPECT_DOUBLE_EQ(s.run_max_s, s.run_p99_s);
}

TEST(Lockstep, ZeroDelayAndSkippedSteps) {
  LockstepChannel up = channel(DirectionConfig{});
  EXPECT_EQ(up.deliver(0).delivery_step, 0);
  EXPECT_EQ(up.deliver(7).delivery_step, 7);  // send steps may skip (lost upstream)
}

TEST(Lockstep, TimeVaryingDelayFollowsTheProfile) {
  DirectionConfig c = cable(33.0, 0.66);  // 2 samples
  c.profile.kind = ProfileKind::kRamp;
  c.profile.start_s = 0.1;
  c.profile.end_s = 0.2;
  c.profile.size_s = 6 * kTs;  // up to 8 samples
  LockstepChannel up = channel(c);
  std::int64_t prev = -1;
  for (std::int64_t k = 0; k < 3600; ++k) {
    const LockstepDelivery d = up.deliver(k);
    ASSERT_GE(d.delivery_step, prev);  // the deterministic part never reorders
    prev = d.delivery_step;
    ASSERT_NEAR(d.remainder_s, d.delay_s - static_cast<double>(d.delay_steps) * kTs, 1e-15);
    if (k < 1200) {
      ASSERT_EQ(d.delay_steps, 2) << k;
    }
    if (k > 2500) {
      ASSERT_EQ(d.delay_steps, 8) << k;
    }
  }
}

TEST(Lockstep, KeepOrderNeverOvertakesReorderDoes) {
  DirectionConfig c = cable(66.0, 0.66);
  c.jitter.distribution = JitterDistribution::kUniform;
  c.jitter.width_s = 6 * kTs;  // +-3 samples
  c.jitter.order = OrderPolicy::kKeep;
  LockstepChannel keep = channel(c, 3);
  c.jitter.order = OrderPolicy::kReorder;
  LockstepChannel reorder = channel(c, 3);
  std::int64_t last_keep = -1, last_reorder = -1;
  int overtakes = 0, held = 0;
  for (std::int64_t k = 0; k < 20000; ++k) {
    const LockstepDelivery a = keep.deliver(k);
    const LockstepDelivery b = reorder.deliver(k);
    ASSERT_GE(a.delivery_step, last_keep);
    ASSERT_GE(a.delivery_step, b.delivery_step);  // keep = max(own, previous)
    ASSERT_GE(b.delivery_step, k + 1);            // 4 - 3 samples at least
    ASSERT_LE(b.delivery_step, k + 7);            // 4 + 3 samples at most
    held += a.delivery_step > b.delivery_step;
    overtakes += b.delivery_step < last_reorder;
    last_keep = a.delivery_step;
    last_reorder = std::max(last_reorder, b.delivery_step);
  }
  EXPECT_GT(overtakes, 1000);
  EXPECT_GT(held, 1000);
}

TEST(Lockstep, OutagesAndLossDropDuplicatesFollow) {
  DirectionConfig c = cable(20.0, 0.59);  // 1.36 samples -> 1
  c.outages = {{0.5, 0.6}};
  c.loss.model = LossModel::kBernoulli;
  c.loss.probability = 0.02;
  c.duplicate.probability = 0.05;
  c.duplicate.delay_s = 3 * kTs;
  LockstepChannel up = channel(c, 8);
  int outage = 0, lost = 0, dup = 0;
  for (std::int64_t k = 0; k < 12000; ++k) {
    const LockstepDelivery d = up.deliver(k);
    const double t = static_cast<double>(k) * kTs;
    if (t >= 0.5 && t < 0.6) {
      ASSERT_EQ(d.fate, Fate::kLostOutage) << k;
      ++outage;
      continue;
    }
    ASSERT_NE(d.fate, Fate::kLostOutage) << k;
    if (d.fate == Fate::kLostRandom) {
      ++lost;
      continue;
    }
    ASSERT_EQ(d.delivery_step, k + 1);
    if (d.duplicated) {
      ++dup;
      ASSERT_EQ(d.duplicate_step, k + 4);
    }
  }
  EXPECT_NEAR(outage, 1200, 1);
  EXPECT_GT(lost, 100);
  EXPECT_GT(dup, 300);
  const StatsSnapshot s = up.stats().snapshot(false);
  EXPECT_EQ(s.dropped_outage, static_cast<std::uint64_t>(outage));
  EXPECT_EQ(s.dropped_loss, static_cast<std::uint64_t>(lost));
  EXPECT_EQ(s.duplicated, static_cast<std::uint64_t>(dup));
  EXPECT_EQ(s.received, s.forwarded - s.duplicated + s.dropped);
}

std::vector<LockstepDelivery> schedule(std::uint64_t seed, Direction d = Direction::kUplink) {
  DirectionConfig c = cable(66.0, 0.66);
  c.jitter.distribution = JitterDistribution::kPareto;
  c.jitter.scale_s = kTs;
  c.jitter.shape = 2.5;
  c.jitter.correlation = 0.4;
  c.jitter.order = OrderPolicy::kReorder;
  c.loss.model = LossModel::kGilbertElliott;
  c.loss.p_good_to_bad = 0.01;
  c.loss.p_bad_to_good = 0.3;
  c.duplicate.probability = 0.01;
  LockstepChannel ch = channel(c, seed, d);
  std::vector<LockstepDelivery> out;
  for (std::int64_t k = 0; k < 5000; ++k) out.push_back(ch.deliver(k));
  return out;
}

bool same(const std::vector<LockstepDelivery>& a, const std::vector<LockstepDelivery>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].fate != b[i].fate || a[i].delivery_step != b[i].delivery_step || a[i].delay_s != b[i].delay_s ||
        a[i].duplicated != b[i].duplicated || a[i].duplicate_step != b[i].duplicate_step) {
      return false;
    }
  }
  return true;
}

TEST(Lockstep, ReplayBySeed) {
  EXPECT_TRUE(same(schedule(77), schedule(77)));
  EXPECT_FALSE(same(schedule(77), schedule(78)));
  EXPECT_FALSE(same(schedule(77, Direction::kUplink), schedule(77, Direction::kDownlink)));
}

TEST(Lockstep, DeliverDoesNotAllocate) {
  DirectionConfig c = cable(66.0, 0.66);
  c.jitter.distribution = JitterDistribution::kNormal;
  c.jitter.std_s = kTs;
  c.loss.model = LossModel::kGilbertElliott;
  c.loss.p_good_to_bad = 0.01;
  c.loss.p_bad_to_good = 0.3;
  c.duplicate.probability = 0.1;
  c.outages = {{0.01, 0.02}};
  c.profile.kind = ProfileKind::kSine;
  c.profile.amplitude_s = 1e-4;
  c.profile.frequency_hz = 5.0;
  LockstepChannel ch = channel(c);
  test::AllocationCounter counter;
  for (std::int64_t k = 0; k < 10000; ++k) ch.deliver(k);
  const StatsSnapshot s = ch.stats().snapshot(true);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(s.forwarded, 0u);
}

}  // namespace
}  // namespace amb::link
