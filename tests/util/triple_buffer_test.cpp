// amb::TripleBuffer: the reader always gets a value the writer wrote whole (never a torn mix of two), the
// newest one, with a fresh flag only once per write; neither side allocates.
#include "core/util/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "tests/support/alloc_counter.hpp"

namespace amb {
namespace {

struct Block {
  std::uint64_t seq = 0;
  std::uint64_t copy[15] = {};  // every entry equals seq in a whole value
};

TEST(TripleBuffer, ReadsTheNewestValueOnceFresh) {
  TripleBuffer<int> box(-1);
  int v = 0;
  EXPECT_FALSE(box.read(v));
  EXPECT_EQ(v, -1);
  box.write(1);
  box.write(2);
  EXPECT_TRUE(box.read(v));
  EXPECT_EQ(v, 2);  // the newest, the older one is gone
  EXPECT_FALSE(box.read(v));
  EXPECT_EQ(v, 2);  // no new write: the same value again, not fresh
  box.write(3);
  EXPECT_TRUE(box.read(v));
  EXPECT_EQ(v, 3);
}

TEST(TripleBuffer, AReaderOnAnotherThreadNeverSeesATornValue) {
  TripleBuffer<Block> box;
  std::atomic<bool> done{false};
  std::uint64_t torn = 0, reads = 0, backwards = 0;
  std::thread reader([&] {
    Block b;
    std::uint64_t last = 0;
    while (!done.load()) {
      box.read(b);
      ++reads;
      for (std::uint64_t c : b.copy) torn += c != b.seq;
      backwards += b.seq < last;
      last = b.seq;
    }
  });
  test::AllocationCounter counter;
  Block b;
  for (std::uint64_t i = 1; i <= 2000000; ++i) {
    b.seq = i;
    for (std::uint64_t& c : b.copy) c = i;
    box.write(b);
  }
  const std::size_t allocations = counter.count();
  done = true;
  reader.join();
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(reads, 0u);
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  Block last;
  box.read(last);
  EXPECT_EQ(last.seq, 2000000u);
}

}  // namespace
}  // namespace amb
