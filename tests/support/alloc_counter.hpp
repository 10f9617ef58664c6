#pragma once
// Counts heap allocations made by the calling thread, to prove that real-time paths do not allocate.
//
//   amb::test::AllocationCounter counter;   // starts counting
//   controller.update(in, out);
//   EXPECT_EQ(counter.count(), 0);
//
// The counter works through a replacement of the global operator new linked into every test binary.
#include <cstddef>

namespace amb::test {

/// Number of allocations made so far by this thread (monotonic).
std::size_t thread_allocation_count() noexcept;

class AllocationCounter {
 public:
  AllocationCounter() noexcept : start_(thread_allocation_count()) {}
  std::size_t count() const noexcept { return thread_allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace amb::test
