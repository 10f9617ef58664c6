#pragma once
// The slow side of a process, apart from its sample path: a thread that calls `tick` every `period`
// (status messages, percentiles, delay warnings, experiment-control polling) until stopped. The loop and
// the tick exchange values only through wait-free boxes (amb::TripleBuffer, atomics), so whatever the tick
// does (a reliable DDS write that waits for a slow reader, a log line) never delays a sample.
//
//   dds::Housekeeping hk(std::chrono::milliseconds(100), [&] { publish_status(); });
//   hk.start();  ... the loop ...  hk.stop();   // stop() runs one last tick
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace amb::dds {

class Housekeeping {
 public:
  Housekeeping(std::chrono::milliseconds period, std::function<void()> tick)
      : period_(period), tick_(std::move(tick)) {}
  ~Housekeeping() { stop(); }
  Housekeeping(const Housekeeping&) = delete;
  Housekeeping& operator=(const Housekeeping&) = delete;

  /// Starts the thread (not real-time safe).
  void start() {
    if (thread_.joinable()) return;
    stopping_ = false;
    thread_ = std::thread([this] { run(); });
  }

  /// Stops the thread after one last tick; returns once it has ended. Safe to call twice.
  void stop() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard<std::mutex> lk(m_);
      stopping_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

  std::uint64_t ticks() const noexcept { return ticks_.load(); }

 private:
  void run() {
    auto next = std::chrono::steady_clock::now() + period_;
    std::unique_lock<std::mutex> lk(m_);
    while (!stopping_) {
      cv_.wait_until(lk, next, [this] { return stopping_; });
      if (stopping_) break;
      lk.unlock();
      tick_();
      ticks_.fetch_add(1);
      lk.lock();
      next += period_;
      const auto now = std::chrono::steady_clock::now();
      if (next < now) next = now + period_;  // a slow tick: skip, do not catch up
    }
    lk.unlock();
    tick_();  // the final state
    ticks_.fetch_add(1);
  }

  std::chrono::milliseconds period_;
  std::function<void()> tick_;
  std::mutex m_;  // guards stopping_ for the condition variable; never taken by a loop
  std::condition_variable cv_;
  bool stopping_ = false;
  std::atomic<std::uint64_t> ticks_{0};
  std::thread thread_;
};

}  // namespace amb::dds
