// Realtime delay line, driven by synthetic clocks: releases in order at the right time, order policy,
// transport compensation, outages relative to the epoch, overflow, duplicates, and no allocation in
// schedule() / pop_due().
#include "core/link/realtime_channel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <type_traits>
#include <vector>

#include "tests/link/link_test_configs.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::link {
namespace {

using test_configs::fixed;

constexpr double kTs = 1.0 / 12000.0;
constexpr std::int64_t kTsNs = 83333;

// About the size of a SensorSample.
struct TestMessage {
  std::uint64_t step = 0;
  std::int64_t stamp_ns = 0;
  double payload[17] = {};
};
static_assert(std::is_trivially_copyable_v<TestMessage> && sizeof(TestMessage) >= 150);

using Channel = RealtimeChannel<TestMessage>;

Channel make(const DirectionConfig& c, RealtimeConfig rt = {}, std::size_t capacity = 0,
             std::uint64_t seed = 1) {
  return Channel(LinkDirection(c, "link.uplink"), seed, Direction::kUplink, rt, kTs, capacity);
}

TestMessage msg(std::uint64_t step) {
  TestMessage m;
  m.step = step;
  m.payload[16] = static_cast<double>(step);
  return m;
}

// Steps a synthetic clock in 1 us ticks, popping what is due; returns what came out in order.
std::vector<Released<TestMessage>> drain(Channel& ch, std::int64_t from_ns, std::int64_t to_ns,
                                         std::vector<std::int64_t>* popped_at = nullptr) {
  std::vector<Released<TestMessage>> out;
  Released<TestMessage> r;
  for (std::int64_t now = from_ns; now <= to_ns; now += 1000) {
    while (ch.pop_due(now, r)) {
      out.push_back(r);
      if (popped_at) popped_at->push_back(now);
    }
  }
  return out;
}

TEST(DelayLine, ReleasesByTimeThenInsertionOrder) {
  DelayLine<TestMessage> line(8);
  line.push(msg(0), 300, 0, false);
  line.push(msg(1), 100, 0, false);
  line.push(msg(2), 200, 0, false);
  line.push(msg(3), 100, 0, false);
  EXPECT_EQ(line.next_release_ns(), 100);
  Released<TestMessage> r;
  EXPECT_FALSE(line.pop_due(99, r));
  std::vector<std::uint64_t> order;
  while (line.pop_due(1000, r)) order.push_back(r.message.step);
  EXPECT_EQ(order, (std::vector<std::uint64_t>{1, 3, 2, 0}));
  EXPECT_EQ(line.next_release_ns(), kNever);
  EXPECT_EQ(line.free_slots(), 8u);
}

TEST(Realtime, FixedDelayReleasesAtArrivalPlusDelay) {
  Channel ch = make(fixed(250e-6), {}, 4096);  // all scheduled before any is popped
  const std::int64_t t0 = 1'000'000'000;
  ch.start(t0);
  for (std::uint64_t k = 0; k < 100; ++k) ch.schedule(msg(k), t0 + static_cast<std::int64_t>(k) * kTsNs);
  EXPECT_EQ(ch.next_release_ns(), t0 + 250000);
  Released<TestMessage> r;
  EXPECT_FALSE(ch.pop_due(t0 + 249999, r));
  std::vector<std::int64_t> popped_at;
  const auto out = drain(ch, t0, t0 + 100 * kTsNs + 300000, &popped_at);
  ASSERT_EQ(out.size(), 100u);
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(out[k].message.step, k);
    EXPECT_EQ(out[k].message.payload[16], static_cast<double>(k));
    EXPECT_EQ(out[k].release_ns, t0 + static_cast<std::int64_t>(k) * kTsNs + 250000);
    EXPECT_EQ(out[k].delay_ns, 250000);
    EXPECT_FALSE(out[k].duplicate);
    EXPECT_GE(popped_at[k], out[k].release_ns);         // never early
    EXPECT_LT(popped_at[k], out[k].release_ns + 1000);  // and within one clock tick
  }
  const StatsSnapshot s = ch.stats().snapshot(false);
  EXPECT_EQ(s.received, 100u);
  EXPECT_EQ(s.forwarded, 100u);
  EXPECT_DOUBLE_EQ(s.run_p50_s, 250e-6);
  EXPECT_DOUBLE_EQ(s.run_max_s, 250e-6);
}

DirectionConfig jittery(OrderPolicy order) {
  DirectionConfig c = fixed(300e-6);
  c.jitter.distribution = JitterDistribution::kNormal;
  c.jitter.std_s = 100e-6;  // > Ts: neighbours would overtake each other
  c.jitter.order = order;
  return c;
}

TEST(Realtime, ReorderReleasesSortedByReleaseTime) {
  Channel ch = make(jittery(OrderPolicy::kReorder), {}, 4096);
  for (std::uint64_t k = 0; k < 2000; ++k) ch.schedule(msg(k), static_cast<std::int64_t>(k) * kTsNs);
  const auto out = drain(ch, 0, 2000 * kTsNs + 2'000'000);
  ASSERT_EQ(out.size(), 2000u);
  int overtakes = 0;
  for (std::size_t i = 1; i < out.size(); ++i) {
    ASSERT_GE(out[i].release_ns, out[i - 1].release_ns);
    overtakes += out[i].message.step < out[i - 1].message.step;
  }
  EXPECT_GT(overtakes, 100);
}

TEST(Realtime, KeepOrderNeverOvertakes) {
  Channel keep = make(jittery(OrderPolicy::kKeep), {}, 4096);
  Channel reorder = make(jittery(OrderPolicy::kReorder), {}, 4096);
  for (std::uint64_t k = 0; k < 2000; ++k) {
    keep.schedule(msg(k), static_cast<std::int64_t>(k) * kTsNs);
    reorder.schedule(msg(k), static_cast<std::int64_t>(k) * kTsNs);
  }
  const auto a = drain(keep, 0, 2000 * kTsNs + 2'000'000);
  auto b = drain(reorder, 0, 2000 * kTsNs + 2'000'000);
  ASSERT_EQ(a.size(), 2000u);
  std::sort(b.begin(), b.end(), [](const auto& x, const auto& y) { return x.message.step < y.message.step; });
  std::int64_t last = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].message.step, k);  // in send order
    // Same seed, same draws: keep = max(own release, previous release).
    last = std::max(last, b[k].release_ns);
    ASSERT_EQ(a[k].release_ns, last);
  }
}

TEST(Realtime, SourceStampCompensatesTransport) {
  RealtimeConfig rt;
  rt.time_base = TimeBase::kSourceStamp;
  rt.max_source_age_s = 0.01;
  Channel ch = make(fixed(200e-6), rt);
  const std::int64_t t = 5'000'000'000;
  // 30 us of DDS transport: released 200 us after the stamp, i.e. 170 us after arrival.
  ch.schedule(msg(0), t, t - 30000);
  // A stamp from the future or too old is not trusted: arrival + delay.
  ch.schedule(msg(1), t + 100, t + 50'000);
  ch.schedule(msg(2), t + 200, t - 20'000'000);
  // Transport longer than the delay: released on arrival, counted late.
  ch.schedule(msg(3), t + 300, t + 300 - 250000);
  Released<TestMessage> r;
  std::vector<Released<TestMessage>> out;
  while (ch.pop_due(t + 1'000'000, r)) out.push_back(r);
  ASSERT_EQ(out.size(), 4u);
  std::sort(out.begin(), out.end(),
            [](const auto& x, const auto& y) { return x.message.step < y.message.step; });
  EXPECT_EQ(out[0].release_ns, t - 30000 + 200000);
  EXPECT_EQ(out[0].delay_ns, 200000);
  EXPECT_EQ(out[1].release_ns, t + 100 + 200000);
  EXPECT_EQ(out[2].release_ns, t + 200 + 200000);
  EXPECT_EQ(out[3].release_ns, std::max<std::int64_t>(t + 300, out[2].release_ns));  // keep order
  EXPECT_EQ(ch.stats().snapshot(false).late, 1u);
}

TEST(Realtime, TransportEstimateIsSubtractedFromArrival) {
  RealtimeConfig rt;
  rt.transport_estimate_s = 20e-6;
  Channel ch = make(fixed(200e-6), rt);
  ch.schedule(msg(0), 1'000'000, 990'000);  // time_base = arrival: the stamp is ignored
  ch.set_transport_estimate_ns(50'000);
  ch.schedule(msg(1), 2'000'000);
  Released<TestMessage> r;
  ASSERT_TRUE(ch.pop_due(10'000'000, r));
  EXPECT_EQ(r.release_ns, 1'000'000 - 20'000 + 200'000);
  ASSERT_TRUE(ch.pop_due(10'000'000, r));
  EXPECT_EQ(r.release_ns, 2'000'000 - 50'000 + 200'000);
}

TEST(Realtime, OutagesAndProfileCountFromTheEpoch) {
  DirectionConfig c = fixed(100e-6);
  c.outages = {{1.0, 1.2}};
  c.profile.kind = ProfileKind::kStep;
  c.profile.time_s = 2.0;
  c.profile.size_s = -50e-6;
  Channel ch = make(c, {}, 64);
  const std::int64_t epoch = 7'000'000'000;
  ch.start(epoch);
  EXPECT_EQ(ch.schedule(msg(0), epoch + 999'999'999), ScheduleResult::kScheduled);
  EXPECT_EQ(ch.schedule(msg(1), epoch + 1'000'000'000), ScheduleResult::kLostOutage);
  EXPECT_EQ(ch.schedule(msg(2), epoch + 1'199'999'999), ScheduleResult::kLostOutage);
  EXPECT_EQ(ch.schedule(msg(3), epoch + 1'200'000'000), ScheduleResult::kScheduled);
  EXPECT_EQ(ch.schedule(msg(4), epoch + 3'000'000'000), ScheduleResult::kScheduled);
  const auto out = drain(ch, epoch + 999'000'000, epoch + 3'001'000'000);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].delay_ns, 100000);
  EXPECT_EQ(out[2].delay_ns, 50000);  // after the step down
  EXPECT_EQ(ch.stats().snapshot(false).dropped_outage, 2u);
}

TEST(Realtime, FullLineDropsAndCountsOverflow) {
  Channel ch = make(fixed(1e-3), {}, 4);
  EXPECT_EQ(ch.capacity(), 4u);
  for (std::uint64_t k = 0; k < 4; ++k) EXPECT_EQ(ch.schedule(msg(k), 0), ScheduleResult::kScheduled);
  EXPECT_EQ(ch.schedule(msg(4), 0), ScheduleResult::kOverflow);
  Released<TestMessage> r;
  ASSERT_TRUE(ch.pop_due(2'000'000, r));
  EXPECT_EQ(ch.schedule(msg(5), 0), ScheduleResult::kScheduled);  // a slot is free again
  const StatsSnapshot s = ch.stats().snapshot(false);
  EXPECT_EQ(s.dropped_overflow, 1u);
  EXPECT_EQ(s.dropped, 1u);
}

TEST(Realtime, DuplicatesFollowTheirOriginal) {
  DirectionConfig c = fixed(100e-6);
  c.duplicate.probability = 1.0;
  c.duplicate.delay_s = 40e-6;
  Channel ch = make(c);
  ch.schedule(msg(9), 1'000'000);
  const auto out = drain(ch, 1'000'000, 2'000'000);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FALSE(out[0].duplicate);
  EXPECT_TRUE(out[1].duplicate);
  EXPECT_EQ(out[1].message.step, 9u);
  EXPECT_EQ(out[1].release_ns - out[0].release_ns, 40000);
  const StatsSnapshot s = ch.stats().snapshot(false);
  EXPECT_EQ(s.duplicated, 1u);
  EXPECT_EQ(s.received, s.forwarded - s.duplicated + s.dropped);
}

TEST(Realtime, RecommendedCapacityCoversTheDelay) {
  DirectionConfig c = fixed(1e-3);  // 12 samples in flight
  const std::size_t n = recommended_capacity(LinkDirection(c, "link.uplink"), kTs);
  EXPECT_GE(n, 12u + 1u);
  Channel ch = make(c);
  EXPECT_EQ(ch.capacity(), n);
  for (std::int64_t k = 0; k < 100000; ++k) {
    ASSERT_EQ(ch.schedule(msg(static_cast<std::uint64_t>(k)), k * kTsNs), ScheduleResult::kScheduled);
    Released<TestMessage> r;
    while (ch.pop_due(k * kTsNs, r)) {
    }
  }
}

TEST(Realtime, ScheduleAndPopDueDoNotAllocate) {
  DirectionConfig c = fixed(300e-6);
  c.jitter.distribution = JitterDistribution::kPareto;
  c.jitter.scale_s = 10e-6;
  c.jitter.shape = 2.5;
  c.jitter.correlation = 0.5;
  c.jitter.order = OrderPolicy::kReorder;
  c.loss.model = LossModel::kGilbertElliott;
  c.loss.p_good_to_bad = 0.01;
  c.loss.p_bad_to_good = 0.3;
  c.duplicate.probability = 0.05;
  c.duplicate.delay_s = 20e-6;
  c.outages = {{0.1, 0.11}};
  c.profile.kind = ProfileKind::kSine;
  c.profile.amplitude_s = 50e-6;
  c.profile.frequency_hz = 10.0;
  Channel ch = make(c);
  ch.start(0);
  Released<TestMessage> r;
  std::uint64_t popped = 0;
  test::AllocationCounter counter;
  for (std::int64_t k = 0; k < 20000; ++k) {
    ch.schedule(msg(static_cast<std::uint64_t>(k)), k * kTsNs, k * kTsNs - 5000);
    while (ch.pop_due(k * kTsNs, r)) ++popped;
  }
  const StatsSnapshot s = ch.stats().snapshot(true);
  const std::size_t allocations = counter.count();
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(popped, 15000u);
  EXPECT_EQ(s.received, s.forwarded - s.duplicated + s.dropped + ch.in_flight());
}

}  // namespace
}  // namespace amb::link
