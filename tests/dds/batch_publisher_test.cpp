// dds::BatchPublisher: the loop's push never waits and never allocates when the writer is stuck (kDrop);
// with kWait nothing is lost and the order is kept; failed writes are counted (kDrop) or retried (kWait).
#include "core/dds/batch_publisher.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "amb/idl/amb_types.h"
#include "tests/support/alloc_counter.hpp"

namespace amb::dds {
namespace {

using Clock = std::chrono::steady_clock;

// A writer that records the batch_seq of what it wrote and can be held (a DDS write stuck waiting for a
// stalled reader) or made to fail.
struct FakeWriter {
  std::atomic<bool> hold{false};
  std::atomic<int> fail_next{0};
  std::mutex m;
  std::vector<std::uint64_t> seqs;
  BatchPublisher<amb::msg::RigLogBatch>::WriteFn fn() {
    return [this](const amb::msg::RigLogBatch& b) {
      while (hold.load()) std::this_thread::sleep_for(std::chrono::microseconds(100));
      if (fail_next.load() > 0) {
        --fail_next;
        return false;
      }
      std::lock_guard<std::mutex> lock(m);
      seqs.push_back(b.batch_seq());
      return true;
    };
  }
};

amb::msg::RigLogBatch batch(std::uint64_t seq) {
  amb::msg::RigLogBatch b;
  b.rig_id(1);
  b.batch_seq(seq);
  b.step_count(24);
  b.sensor()[23].step(seq);
  return b;
}

TEST(BatchPublisher, PushIntoAStuckWriterNeverWaitsNorAllocates) {
  FakeWriter w;
  w.hold = true;
  BatchPublisher<amb::msg::RigLogBatch> pub(w.fn(), Overflow::kDrop, 8);
  const amb::msg::RigLogBatch b = batch(0);
  int accepted = 0, refused = 0;
  double max_push_ms = 0.0;
  amb::test::AllocationCounter counter;
  for (int k = 0; k < 2000; ++k) {
    const auto t0 = Clock::now();
    (pub.push(b) ? accepted : refused)++;
    max_push_ms = std::max(max_push_ms, std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  EXPECT_EQ(counter.count(), 0u);
  // The thread holds one batch in the stuck write and the ring the rest: at most 8 + 1 accepted.
  EXPECT_GE(accepted, 8);
  EXPECT_LE(accepted, 9);
  EXPECT_EQ(refused, 2000 - accepted);
  EXPECT_EQ(pub.dropped(), static_cast<std::uint64_t>(refused));
  EXPECT_LT(max_push_ms, 100.0) << "a push waited for the writer";  // a waiting push would hang
  w.hold = false;
  ASSERT_TRUE(pub.drain(std::chrono::seconds(5)));
  EXPECT_EQ(pub.written(), static_cast<std::uint64_t>(accepted));
}

TEST(BatchPublisher, WaitModeLosesNothingAndKeepsTheOrder) {
  FakeWriter w;
  BatchPublisher<amb::msg::RigLogBatch> pub(w.fn(), Overflow::kWait, 4);
  w.fail_next = 5;  // the first write fails five times: retried, not lost
  w.hold = true;
  std::atomic<int> pushed{0};
  std::thread producer([&] {
    for (std::uint64_t k = 0; k < 500; ++k) {
      EXPECT_TRUE(pub.push(batch(k)));
      ++pushed;
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_LE(pushed.load(), 5) << "push did not wait for a slot";
  w.hold = false;
  producer.join();
  ASSERT_TRUE(pub.drain(std::chrono::seconds(10)));
  pub.stop();
  EXPECT_EQ(pub.written(), 500u);
  EXPECT_EQ(pub.dropped(), 0u);
  EXPECT_EQ(pub.write_failures(), 0u);
  ASSERT_EQ(w.seqs.size(), 500u);
  for (std::size_t i = 0; i < w.seqs.size(); ++i) ASSERT_EQ(w.seqs[i], i);
}

TEST(BatchPublisher, DropModeCountsAFailedWriteAndGoesOn) {
  FakeWriter w;
  BatchPublisher<amb::msg::RigLogBatch> pub(w.fn(), Overflow::kDrop, 16);
  w.fail_next = 3;
  for (std::uint64_t k = 0; k < 10; ++k) {
    ASSERT_TRUE(pub.push(batch(k)));
    ASSERT_TRUE(pub.drain(std::chrono::seconds(5)));
  }
  pub.stop();
  EXPECT_EQ(pub.write_failures(), 3u);
  EXPECT_EQ(pub.written(), 7u);
  EXPECT_EQ(w.seqs, (std::vector<std::uint64_t>{3, 4, 5, 6, 7, 8, 9}));
}

TEST(BatchPublisher, StopWritesWhatIsQueuedAndPushAfterStopIsRefused) {
  FakeWriter w;
  auto pub = std::make_unique<BatchPublisher<amb::msg::RigLogBatch>>(w.fn(), Overflow::kWait, 64);
  for (std::uint64_t k = 0; k < 50; ++k) ASSERT_TRUE(pub->push(batch(k)));
  pub->stop();
  EXPECT_EQ(w.seqs.size(), 50u);
  EXPECT_FALSE(pub->push(batch(50)));
  EXPECT_EQ(pub->dropped(), 1u);
  EXPECT_THROW(BatchPublisher<amb::msg::RigLogBatch>(w.fn(), Overflow::kDrop, 1), std::invalid_argument);
}

}  // namespace
}  // namespace amb::dds
