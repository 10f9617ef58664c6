#pragma once
// Takes the log batches' DDS writes out of the real-time loops. A reliable Fast DDS write is not real-time
// safe: Fast DDS 2.9 allocates in every one (10-13 allocations per RigLogBatch write, in the StatefulWriter
// and the shared-memory transport, counted with tests/support/alloc_counter.hpp), takes the writer's
// mutex, which its event thread also holds, and waits up to max_blocking_time when the history is full of
// batches a slow reader has not acknowledged. So the loop only copies a full batch into
// a preallocated ring, and a thread of the publisher's own makes the write:
//
//   dds::BatchPublisher<amb::msg::RigLogBatch> pub([&w](const auto& b) { return w.write(b); },
//                                                  dds::Overflow::kDrop);   // realtime; kWait in lockstep
//   dds::LogBatcher<amb::msg::RigLogBatch> log(rig_id, [&pub](const auto& b) { return pub.push(b); });
//   ...                                           // the loop: log.append(), log.flush_due()
//   log.flush(); pub.drain(30 s); w.wait_acknowledged(...);   // end of the run
//
// The producers wire the three together through dds::LogPath (core/dds/log_path.hpp).
//
// The ring is single-producer (the loop), single-consumer (the publisher's thread): two atomic indices and
// a POSIX semaphore to wake the thread (sem_post neither blocks nor allocates). With Overflow::kDrop a push
// into a full ring fails at once: the batch is lost, counted, and its batch_seq is missing at the monitor,
// but the loop does not wait. With Overflow::kWait (lockstep, where nothing may be lost and nothing runs
// against a clock) push waits for a slot, and a write that fails is retried until it succeeds or the
// publisher is stopped.
#include <semaphore.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace amb::dds {

enum class Overflow { kDrop, kWait };

template <typename Batch>
class BatchPublisher {
 public:
  /// Writes one batch to DDS; false if it could not.
  using WriteFn = std::function<bool(const Batch&)>;
  /// 64 batches: 128 ms of a producer at one batch per 2 ms, ~1.3 MB of RigLogBatch.
  static constexpr std::size_t kDefaultSlots = 64;

  /// Configure step: allocates the ring and starts the thread. Throws std::invalid_argument for slots < 2.
  BatchPublisher(WriteFn write, Overflow overflow, std::size_t slots = kDefaultSlots)
      : write_(std::move(write)), overflow_(overflow), ring_(checked(slots)) {
    if (sem_init(&ready_, 0, 0) != 0) throw std::runtime_error("BatchPublisher: sem_init failed");
    thread_ = std::thread([this] { run(); });
  }
  ~BatchPublisher() { stop(); }
  BatchPublisher(const BatchPublisher&) = delete;
  BatchPublisher& operator=(const BatchPublisher&) = delete;

  /// Queues a copy of `b` for the thread to write. REAL-TIME SAFE with Overflow::kDrop: no allocation, no
  /// lock, no wait (a full ring returns false at once). With Overflow::kWait it waits for a free slot.
  bool push(const Batch& b) noexcept {
    if (stopping_.load(std::memory_order_relaxed)) {
      ++dropped_;
      return false;
    }
    const std::size_t head = head_.load(std::memory_order_relaxed);
    while (head - tail_.load(std::memory_order_acquire) >= ring_.size()) {
      if (overflow_ == Overflow::kDrop || stopping_.load(std::memory_order_relaxed)) {
        ++dropped_;
        return false;
      }
      waiting_.store(true, std::memory_order_relaxed);  // kWait: the reader has stopped taking batches
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (overflow_ == Overflow::kWait) waiting_.store(false, std::memory_order_relaxed);
    ring_[head % ring_.size()] = b;
    head_.store(head + 1, std::memory_order_release);
    sem_post(&ready_);
    return true;
  }

  /// kWait: the producer is waiting for a free slot now (its reader, the monitor, is not taking the
  /// batches). Read by another thread, to say so.
  bool waiting() const noexcept { return waiting_.load(std::memory_order_relaxed); }

  /// Waits until the thread has handed every queued batch to the writer (end of the run; not real-time
  /// safe). False on timeout.
  bool drain(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (tail_.load(std::memory_order_acquire) != head_.load(std::memory_order_acquire)) {
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return true;
  }

  /// Writes what is queued (kWait: retrying a failing write for at most 1 s) and joins the thread; push()
  /// is refused from then on. Idempotent.
  void stop() {
    if (!thread_.joinable()) return;
    drain(std::chrono::seconds(5));
    stopping_.store(true);
    sem_post(&ready_);
    thread_.join();
    sem_destroy(&ready_);
  }

  /// Batches written by the thread, writes that failed (kDrop: those batches are lost), and pushes refused
  /// because the ring was full.
  std::uint64_t written() const noexcept { return written_.load(); }
  std::uint64_t write_failures() const noexcept { return failed_.load(); }
  std::uint64_t dropped() const noexcept { return dropped_.load(); }
  std::size_t slots() const noexcept { return ring_.size(); }

 private:
  static std::size_t checked(std::size_t slots) {
    if (slots < 2)
      throw std::invalid_argument("BatchPublisher: slots = " + std::to_string(slots) + ": must be >= 2");
    return slots;
  }

  void run() {
    for (;;) {
      timespec until{};
      clock_gettime(CLOCK_MONOTONIC, &until);
      until.tv_nsec += 100'000'000;
      if (until.tv_nsec >= 1'000'000'000) {
        until.tv_nsec -= 1'000'000'000;
        ++until.tv_sec;
      }
      sem_clockwait(&ready_, CLOCK_MONOTONIC, &until);  // woken by push(), or every 100 ms
      const std::size_t head = head_.load(std::memory_order_acquire);
      std::size_t tail = tail_.load(std::memory_order_relaxed);
      while (tail != head) {
        write_one(ring_[tail % ring_.size()]);
        ++tail;
        tail_.store(tail, std::memory_order_release);
      }
      if (stopping_.load() && tail_.load() == head_.load()) return;
    }
  }

  void write_one(const Batch& b) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    for (;;) {
      if (write_(b)) {
        ++written_;
        return;
      }
      if (overflow_ == Overflow::kDrop || (stopping_.load() && std::chrono::steady_clock::now() >= give_up)) {
        ++failed_;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

  WriteFn write_;
  Overflow overflow_;
  std::vector<Batch> ring_;
  std::atomic<std::size_t> head_{0};  // next slot the loop fills (written by push only)
  std::atomic<std::size_t> tail_{0};  // next slot the thread writes (written by the thread only)
  std::atomic<bool> stopping_{false};
  std::atomic<bool> waiting_{false};
  std::atomic<std::uint64_t> written_{0}, failed_{0}, dropped_{0};
  sem_t ready_{};
  std::thread thread_;
};

}  // namespace amb::dds
