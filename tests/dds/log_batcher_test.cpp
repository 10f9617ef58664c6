// dds::LogBatcher: records go out in order, in batches written when a lane is full, when the oldest record
// is max_age old, and at flush(); batch_seq counts every batch (lost ones too); appending allocates
// nothing, with a test type and with the real RigLogBatch.
#include "core/dds/log_batcher.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "tests/support/alloc_counter.hpp"

namespace {

// A batch of the shape of the generated types: two lanes of capacity 4 and 2.
struct TestBatch {
  std::uint32_t rig_id_ = 0;
  std::uint64_t batch_seq_ = 0;
  std::uint32_t a_count = 0, b_count = 0;
  std::array<int, 4> a{};
  std::array<int, 2> b{};
  void rig_id(std::uint32_t v) { rig_id_ = v; }
  void batch_seq(std::uint64_t v) { batch_seq_ = v; }
};

}  // namespace

namespace amb::dds {
template <>
struct BatchLayout<TestBatch> {
  static constexpr std::size_t kLanes = 2;
  static constexpr std::array<std::size_t, kLanes> kCapacity{4, 2};
  static void set_counts(TestBatch& t, const std::array<std::uint32_t, kLanes>& n) noexcept {
    t.a_count = n[0];
    t.b_count = n[1];
  }
};
}  // namespace amb::dds

namespace {

using amb::dds::LogBatcher;

// What a writer received: a copy of every batch.
struct Sink {
  std::vector<TestBatch> batches;
  bool accept = true;
  LogBatcher<TestBatch>::WriteFn fn() {
    return [this](const TestBatch& b) {
      batches.push_back(b);
      return accept;
    };
  }
};

void add_a(LogBatcher<TestBatch>& log, std::int64_t now, int v) {
  log.append<0>(now, [v](TestBatch& b, std::size_t i) { b.a[i] = v; });
}
void add_b(LogBatcher<TestBatch>& log, std::int64_t now, int v) {
  log.append<1>(now, [v](TestBatch& b, std::size_t i) { b.b[i] = v; });
}

TEST(LogBatcher, WritesAFullLaneAtFlushDueInOrder) {
  Sink sink;
  LogBatcher<TestBatch> log(7, sink.fn(), 1'000'000);
  for (int k = 0; k < 3; ++k) add_a(log, 0, k);
  EXPECT_FALSE(log.full());
  EXPECT_TRUE(log.flush_due(10));  // young and not full: nothing written
  EXPECT_TRUE(sink.batches.empty());
  add_a(log, 0, 3);
  EXPECT_TRUE(log.full());
  EXPECT_TRUE(sink.batches.empty());  // append never writes a batch that just became full
  EXPECT_TRUE(log.flush_due(10));
  ASSERT_EQ(sink.batches.size(), 1u);
  const TestBatch& b = sink.batches[0];
  EXPECT_EQ(b.rig_id_, 7u);
  EXPECT_EQ(b.batch_seq_, 0u);
  EXPECT_EQ(b.a_count, 4u);
  EXPECT_EQ(b.b_count, 0u);
  EXPECT_EQ(b.a, (std::array<int, 4>{0, 1, 2, 3}));
  EXPECT_TRUE(log.empty());
  EXPECT_EQ(log.batches_written(), 1u);
}

TEST(LogBatcher, LanesFillIndependently) {
  Sink sink;
  LogBatcher<TestBatch> log(1, sink.fn(), 1'000'000);
  add_a(log, 0, 10);
  add_b(log, 0, 20);
  add_b(log, 0, 21);  // lane 1 (capacity 2) is full, lane 0 holds one
  EXPECT_TRUE(log.full());
  log.flush_due(0);
  ASSERT_EQ(sink.batches.size(), 1u);
  EXPECT_EQ(sink.batches[0].a_count, 1u);
  EXPECT_EQ(sink.batches[0].b_count, 2u);
  EXPECT_EQ(sink.batches[0].a[0], 10);
  EXPECT_EQ(sink.batches[0].b, (std::array<int, 2>{20, 21}));
  EXPECT_EQ(log.records(0), 1u);
  EXPECT_EQ(log.records(1), 2u);
}

TEST(LogBatcher, AppendToAFullLaneWritesItFirst) {
  Sink sink;
  LogBatcher<TestBatch> log(1, sink.fn(), 1'000'000);
  for (int k = 0; k < 5; ++k) add_a(log, 0, k);  // no flush_due between: the fifth append writes the four
  ASSERT_EQ(sink.batches.size(), 1u);
  EXPECT_EQ(sink.batches[0].a_count, 4u);
  EXPECT_EQ(log.pending(0), 1u);
  log.flush();
  ASSERT_EQ(sink.batches.size(), 2u);
  EXPECT_EQ(sink.batches[1].batch_seq_, 1u);
  EXPECT_EQ(sink.batches[1].a_count, 1u);
  EXPECT_EQ(sink.batches[1].a[0], 4);
}

TEST(LogBatcher, FlushWritesThePartialBatchAndNothingWhenEmpty) {
  Sink sink;
  LogBatcher<TestBatch> log(1, sink.fn(), 1'000'000);
  EXPECT_TRUE(log.flush());
  EXPECT_TRUE(sink.batches.empty());
  add_a(log, 0, 5);
  add_b(log, 0, 6);
  EXPECT_TRUE(log.flush());
  ASSERT_EQ(sink.batches.size(), 1u);
  EXPECT_EQ(sink.batches[0].a_count, 1u);
  EXPECT_EQ(sink.batches[0].b_count, 1u);
  EXPECT_TRUE(log.flush());
  EXPECT_EQ(sink.batches.size(), 1u);  // nothing pending: no empty batch
}

TEST(LogBatcher, FlushDueWritesWhenTheOldestRecordIsMaxAgeOld) {
  Sink sink;
  LogBatcher<TestBatch> log(1, sink.fn(), 20'000'000);  // 20 ms
  add_a(log, 1'000'000'000, 1);
  add_a(log, 1'015'000'000, 2);  // the age counts from the oldest pending record
  EXPECT_TRUE(log.flush_due(1'019'999'999));
  EXPECT_TRUE(sink.batches.empty());
  EXPECT_TRUE(log.flush_due(1'020'000'000));
  ASSERT_EQ(sink.batches.size(), 1u);
  EXPECT_EQ(sink.batches[0].a_count, 2u);
  // The next batch's age starts at its own first record.
  add_a(log, 1'030'000'000, 3);
  EXPECT_TRUE(log.flush_due(1'040'000'000));
  EXPECT_EQ(sink.batches.size(), 1u);
  EXPECT_TRUE(log.flush_due(1'050'000'000));
  EXPECT_EQ(sink.batches.size(), 2u);
}

TEST(LogBatcher, AFailedWriteIsCountedAndItsSequenceNumberSkipped) {
  Sink sink;
  LogBatcher<TestBatch> log(1, sink.fn(), 1'000'000);
  add_a(log, 0, 1);
  sink.accept = false;
  EXPECT_FALSE(log.flush());
  sink.accept = true;
  add_a(log, 0, 2);
  EXPECT_TRUE(log.flush());
  ASSERT_EQ(sink.batches.size(), 2u);
  EXPECT_EQ(sink.batches[1].batch_seq_, 1u);  // the reader sees seq 1 after 0 was lost: one batch lost
  EXPECT_EQ(log.write_failures(), 1u);
  EXPECT_EQ(log.batches_written(), 1u);
  EXPECT_EQ(log.next_seq(), 2u);
}

TEST(LogBatcher, AppendAndFlushDueAllocateNothing) {
  std::size_t written = 0;
  LogBatcher<TestBatch> log(
      1, [&written](const TestBatch&) { return ++written > 0; }, 1'000'000);
  amb::test::AllocationCounter counter;
  for (int k = 0; k < 1000; ++k) {
    add_a(log, k, k);
    add_b(log, k, k);
    log.flush_due(k);
  }
  log.flush();
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(written, 500u);  // lane 1 (capacity 2) fills every second step
}

// The real rig batch (20 kB of fixed arrays): copying a sample and a truth into it allocates nothing, and
// a full batch carries the steps in order.
TEST(LogBatcher, RigLogBatchAppendsWithoutAllocating) {
  std::vector<std::uint64_t> steps;
  steps.reserve(4096);
  std::size_t batches = 0;
  LogBatcher<amb::msg::RigLogBatch> log(3, [&](const amb::msg::RigLogBatch& b) {
    EXPECT_EQ(b.rig_id(), 3u);
    EXPECT_EQ(b.batch_seq(), batches);
    EXPECT_EQ(b.command_count(), b.step_count());
    for (std::size_t i = 0; i < b.step_count(); ++i) {
      EXPECT_EQ(b.truth()[i].step(), b.sensor()[i].step());
      EXPECT_EQ(b.command()[i].apply_step(), b.sensor()[i].step());
      steps.push_back(b.sensor()[i].step());
    }
    ++batches;
    return true;
  });
  amb::msg::SensorSample s;
  amb::msg::RigTruth t;
  amb::msg::ActuatorCommand c;
  s.channel_count(4);
  amb::test::AllocationCounter counter;
  constexpr std::uint64_t kSteps = 1000;
  for (std::uint64_t k = 0; k < kSteps; ++k) {
    s.step(k);
    s.sensor_V()[0] = 1e-3 * static_cast<double>(k);
    t.step(k);
    c.apply_step(k);
    log.append<1>(0, [&](amb::msg::RigLogBatch& b, std::size_t i) { b.command()[i] = c; });
    log.append<0>(0, [&](amb::msg::RigLogBatch& b, std::size_t i) {
      b.sensor()[i] = s;
      b.truth()[i] = t;
    });
    log.flush_due(0);
  }
  const std::size_t appended_allocations = counter.count();
  log.flush();
  EXPECT_EQ(appended_allocations, 0u);
  ASSERT_EQ(steps.size(), kSteps);
  for (std::uint64_t k = 0; k < kSteps; ++k) ASSERT_EQ(steps[k], k);
  EXPECT_EQ(batches, (kSteps + amb::msg::kLogBatchCapacity - 1) / amb::msg::kLogBatchCapacity);
}

TEST(BatchSequenceCounter, CountsTheBatchesMissingBetweenSequenceNumbers) {
  amb::dds::BatchSequenceCounter c;
  for (std::uint64_t seq : {0, 1, 2, 5, 6, 9}) c.add(seq);  // 3, 4, 7, 8 lost
  EXPECT_EQ(c.received, 6u);
  EXPECT_EQ(c.lost, 4u);
  EXPECT_EQ(c.next_seq, 10u);
  c.add(4);  // a late or repeated batch is not a loss
  EXPECT_EQ(c.lost, 4u);
  EXPECT_EQ(c.next_seq, 10u);
  amb::dds::BatchSequenceCounter first_lost;
  first_lost.add(2);  // the first two batches never arrived
  EXPECT_EQ(first_lost.lost, 2u);
}

}  // namespace
