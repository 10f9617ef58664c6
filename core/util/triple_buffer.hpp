#pragma once
// A wait-free handover of the newest value of a trivially copyable T from one thread to another (the
// ros2_control realtime-buffer pattern, without its try-lock): three slots, the writer fills its own and
// publishes it with one atomic exchange, the reader takes the newest published slot with another. Neither
// side ever waits, allocates or throws, so either side may be a real-time loop.
//
//   TripleBuffer<Counters> box;
//   box.write(c);                 // writer thread (e.g. the loop, every sample)
//   Counters c; box.read(c);      // reader thread (e.g. the 10 Hz housekeeping): the newest written value
#include <atomic>
#include <cstdint>
#include <type_traits>

namespace amb {

template <typename T>
class TripleBuffer {
  static_assert(std::is_trivially_copyable_v<T>, "TripleBuffer holds trivially copyable values only");

 public:
  TripleBuffer() = default;
  explicit TripleBuffer(const T& initial) {
    for (T& s : slot_) s = initial;
  }
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  /// Publishes `v` as the newest value. One writer thread only. REAL-TIME SAFE (wait-free).
  void write(const T& v) noexcept {
    slot_[back_] = v;
    const std::uint8_t prev =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
  }

  /// Copies the newest published value into `out`; returns true if it is newer than the last read (else
  /// `out` gets the last read value again). One reader thread only. REAL-TIME SAFE (wait-free).
  bool read(T& out) noexcept {
    bool fresh = false;
    if ((middle_.load(std::memory_order_acquire) & kFresh) != 0) {
      const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = prev & kIndex;
      fresh = true;
    }
    out = slot_[front_];
    return fresh;
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3, kFresh = 0x4;
  T slot_[3]{};
  std::uint8_t back_ = 0;                // the writer's slot
  std::atomic<std::uint8_t> middle_{1};  // the published slot, kFresh while the reader has not taken it
  std::uint8_t front_ = 2;               // the reader's slot
};

}  // namespace amb
