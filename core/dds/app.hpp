#pragma once
// What every process of the layout shares besides its data topics: the lifecycle announcement that
// amb-run supervises (ProcessState), the experiment-control topic it obeys (ExperimentControl), signal
// handling, and the common command line.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/participant.hpp"

namespace amb::dds {

/// Set by SIGINT/SIGTERM (install_stop_signals) or by a STOP command.
std::atomic<bool>& stop_requested();
void install_stop_signals();

/// Monotonic clock in ns (CLOCK_MONOTONIC).
std::int64_t monotonic_ns() noexcept;
/// CLOCK_REALTIME minus CLOCK_MONOTONIC, in ns: Fast DDS stamps receptions on the system clock. REAL-TIME
/// SAFE.
std::int64_t realtime_minus_monotonic_ns() noexcept;

/// Announces a process's lifecycle state on one or two domains.
class ProcessAnnouncer {
 public:
  ProcessAnnouncer(std::string process, std::uint32_t rig_id, Participant& a, Participant* b = nullptr);
  void announce(std::uint32_t state, std::uint64_t step = 0, const std::string& message = "");

 private:
  std::string process_;
  std::uint32_t rig_id_;
  std::unique_ptr<Writer<amb::msg::ProcessStatePubSubType>> wa_, wb_;
};

/// Listens for START / STOP / events from amb-run.
class ControlListener {
 public:
  ControlListener(Participant& p, std::uint32_t rig_id);
  /// Takes pending control samples; returns true once START has been seen. Sets stop_requested() on STOP.
  bool poll();
  bool started() const { return started_; }
  /// Blocks until START (true) or stop/timeout (false).
  bool wait_start(std::chrono::milliseconds timeout);

 private:
  Reader<amb::msg::ExperimentControlPubSubType> reader_;
  std::uint32_t rig_id_;
  bool started_ = false;
};

/// The QoS profile of the log batches (RigLogBatch, ShoreLogBatch, LinkSampleBatch): "log_batch" when the
/// participant's QoS file defines it for both writers and readers, else "log". Both are reliable keep-all;
/// "log_batch" preallocates histories sized for batches of up to ~20 kB instead of the ~100 B samples that
/// "log" preallocates 2048 (writer) and 4096 (reader) of: with "log" the monitor's three batch readers
/// alone hold about 110 MiB (bench/monitor_feed_bench.cpp, RssAnon).
std::string log_batch_profile(Participant& p);

/// The profile of the control path for a timing mode.
inline std::string control_profile(const std::string& mode) {
  return mode == "lockstep" ? "control_lockstep" : "control_realtime";
}

}  // namespace amb::dds
