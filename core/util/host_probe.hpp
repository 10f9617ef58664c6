#pragma once
// What this host gives a real-time loop before any of ours runs on it: one bare periodic thread per CPU,
// pinned there at SCHED_FIFO (SCHED_OTHER without the privilege), sleeping to absolute deadlines on
// CLOCK_MONOTONIC at the loop's rate and doing nothing else. How late each wake-up comes is the floor under
// every loop of the system: a rig step cannot start on schedule more often than this thread wakes on time.
//
//   const amb::HostProbe p = amb::probe_host({.seconds = 10, .rate_hz = 6000, .priority = 60});
//   p.cpus[0].wake.quantile_ns(0.999);   // the host's p99.9 wake-up latency on CPU 0
//   p.needed_jitter_budget_steps();      // samples of playout buffer that cover it
//
// Also read: the hypervisor's steal time over the probe (/proc/stat) and the kernel's preemption model
// (PREEMPT_RT, or PREEMPT_DYNAMIC's mode from debugfs or the kernel log). A kernel that does not preempt
// a task inside a system call ("none") makes a real-time thread wait for it: stalls of milliseconds under
// load, whatever the thread's priority. Used by amb-hostcheck and by amb-run (`[run] host_check_s`).
// Not real-time code itself: it creates threads and reads files.
#include <cstdint>
#include <string>
#include <vector>

#include "core/util/latency_histogram.hpp"

namespace amb {

struct HostProbeOptions {
  double seconds = 10.0;
  double rate_hz = 6000.0;
  int priority = 60;       // SCHED_FIFO priority of the probe threads (1..98)
  std::vector<int> cpus;   // empty: every CPU this process may run on
};

struct HostProbeCpu {
  int cpu = 0;
  bool fifo = false;                // the thread ran at SCHED_FIFO (false: refused, SCHED_OTHER)
  LatencyHistogram wake;            // wake-up minus deadline, every period
  std::uint64_t behind_schedule = 0;  // wake-ups more than one period late
  std::uint64_t over_1ms = 0, over_3ms = 0, over_10ms = 0;
};

struct HostProbe {
  HostProbeOptions options;
  std::vector<HostProbeCpu> cpus;
  double steal_s = 0.0;             // the hypervisor's steal time summed over every CPU during the probe
  std::string kernel;               // /proc/sys/kernel/osrelease and version
  std::string preemption;           // "full", "voluntary", "none", "lazy", "rt" or "unknown"
  std::string preemption_source;    // where that came from

  /// The largest fraction of wake-ups behind schedule over the CPUs.
  double worst_behind_fraction() const;
  /// ceil(worst p99.9 wake-up latency / period) + 1: the playout buffer that covers this host's own stalls.
  std::int64_t needed_jitter_budget_steps() const;
};

/// Runs the probe (blocks for options.seconds). Throws std::invalid_argument naming the option for a rate or
/// duration out of range (rate 1 Hz .. 100 kHz, 0.1 .. 3600 s).
HostProbe probe_host(const HostProbeOptions& options);

/// The kernel's preemption model and where it was read (no probe).
void read_preemption_model(std::string& model, std::string& source);

}  // namespace amb
