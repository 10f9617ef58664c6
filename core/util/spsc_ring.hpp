#pragma once
// A fixed-capacity queue from exactly one producer thread to exactly one consumer thread (Lamport's ring):
// each side owns one index and only reads the other's, so push() and pop() are wait-free, take no lock and
// never allocate. The slots are allocated once, at construction.
//
//   SpscRing<Item> ring(1024);     // configure (allocates)
//   if (!ring.push(item)) ...      // producer: false when full (nothing stored)
//   while (ring.pop(item)) ...     // consumer: false when empty
#include <atomic>
#include <cstddef>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace amb {

template <typename T>
class SpscRing {
  static_assert(std::is_default_constructible_v<T> && std::is_copy_assignable_v<T>,
                "items are copied into preallocated slots");

 public:
  /// `capacity` is rounded up to a power of two. Configure step: allocates, throws std::invalid_argument
  /// for 0.
  explicit SpscRing(std::size_t capacity) : slots_(round_up(capacity)), mask_(slots_.size() - 1) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  /// Producer thread only. REAL-TIME SAFE (wait-free).
  bool push(const T& item) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail - head_.load(std::memory_order_acquire) == slots_.size()) return false;
    slots_[tail & mask_] = item;
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Consumer thread only. REAL-TIME SAFE (wait-free).
  bool pop(T& out) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head == tail_.load(std::memory_order_acquire)) return false;
    out = slots_[head & mask_];
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Either thread; exact only on the consumer's side.
  bool empty() const noexcept {
    return head_.load(std::memory_order_acquire) == tail_.load(std::memory_order_acquire);
  }
  std::size_t capacity() const noexcept { return slots_.size(); }

 private:
  static std::size_t round_up(std::size_t n) {
    if (n == 0) throw std::invalid_argument("SpscRing: capacity must be > 0");
    std::size_t p = 1;
    while (p < n) p <<= 1;
    return p;
  }

  std::vector<T> slots_;
  std::size_t mask_;
  // Apart on their own cache lines: the producer writes tail_, the consumer head_.
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

}  // namespace amb
