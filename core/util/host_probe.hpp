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
// With options.idle_latency_us the probe holds that PM QoS request while it runs, so it measures the host
// as a run with the same placement key sees it. Also read: the hypervisor's steal time over the probe (/proc/stat) and the kernel's preemption model
// (PREEMPT_RT, or PREEMPT_DYNAMIC's mode from debugfs or the kernel log),
// and the DAMON memory monitors that are on (read_damon_monitors). A kernel that does not preempt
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
  // Held during the probe (core/util/cpu_idle_latency.hpp), as a placement's idle_latency_us holds it
  // during a run: 0 keeps idle CPUs polling. -1: no request of the probe's own.
  int idle_latency_us = -1;
};

struct HostProbeCpu {
  int cpu = 0;
  bool fifo = false;                // the thread ran at SCHED_FIFO (false: refused, SCHED_OTHER)
  LatencyHistogram wake;            // wake-up minus deadline, every period
  std::uint64_t behind_schedule = 0;  // wake-ups more than one period late
  std::uint64_t over_1ms = 0, over_3ms = 0, over_10ms = 0;
};

/// A kernel memory monitor that runs beside the loops: DAMON (Data Access MONitor), as a kdamond thread
/// started through the sysfs admin interface (kdamonds/N/state "on") or as the damon_reclaim and
/// damon_lru_sort modules (parameters/enabled "Y"). At every aggregation interval its kernel thread walks the
/// monitored memory and applies its schemes (a pageout of the pages it found cold, say). On a kernel that does
/// not preempt (preemption "none") that work keeps its CPU until it yields, and a real-time thread that wants
/// the CPU waits for it, whatever its priority (docs/performance.md, 2026-12-25: up to 20 ms at a stretch
/// on the development VM once a build's page cache had gone cold).
struct KernelMemoryMonitor {
  std::string name;                  // "kdamond 0", "damon_reclaim"
  long pid = -1;                     // its kernel thread (-1: not readable)
  std::string operations;            // "paddr", "vaddr", "fvaddr" ("": not readable)
  double aggregation_s = 0.0;        // 0: not readable
  std::vector<std::string> actions;  // its schemes' actions
  std::string stop_path;             // writing stop_value there stops it (as root); start_value starts it again
  std::string stop_value;
  std::string start_value;
};

/// The DAMON monitors that are on, read from `kdamonds_dir` (the admin interface's kdamonds directory) and
/// `modules_dir` (damon_reclaim, damon_lru_sort). Empty when DAMON is off or not in the kernel. Reads files
/// only; a directory that does not exist is no monitor.
std::vector<KernelMemoryMonitor> read_damon_monitors(
    const std::string& kdamonds_dir = "/sys/kernel/mm/damon/admin/kdamonds",
    const std::string& modules_dir = "/sys/module");

struct HostProbe {
  HostProbeOptions options;
  std::vector<HostProbeCpu> cpus;
  double steal_s = 0.0;             // the hypervisor's steal time summed over every CPU during the probe
  std::string kernel;               // /proc/sys/kernel/osrelease and version
  std::string preemption;           // "full", "voluntary", "none", "lazy", "rt" or "unknown"
  std::string preemption_source;    // where that came from
  std::string idle;                 // the probe's idle latency request, as done (or why not)
  long idle_latency_limit_us = -1;  // the kernel's CPU latency limit during the probe (-1: not readable)
  std::vector<KernelMemoryMonitor> damon;  // DAMON monitors on during the probe

  /// The largest fraction of wake-ups behind schedule over the CPUs.
  double worst_behind_fraction() const;
  /// ceil(worst p99.9 wake-up latency / period) + 1: the playout buffer that covers this host's own stalls.
  std::int64_t needed_jitter_budget_steps() const;
};

/// What takes a CPU away from a running thread: a busy thread per CPU (SCHED_OTHER, so the real-time throttle
/// does not cut into it) reads the clock back to back, and every gap longer than `threshold_ns` between
/// two readings is an interruption: an interrupt, a kernel thread, another task, or (in a VM) the
/// hypervisor running something else on the physical core. A loop whose period is shorter than the longest
/// recurring gap cannot keep its schedule, whatever its priority.
struct InterruptionProbeCpu {
  int cpu = 0;
  double seconds = 0.0;
  LatencyHistogram gaps;               // every gap longer than the threshold
  std::int64_t lost_ns = 0;            // their sum
  std::int64_t recurrence_ns = 0;      // the median time between two gaps over 100 us (0: fewer than 3)
  std::uint64_t over_100us = 0;
};

struct InterruptionProbe {
  std::int64_t threshold_ns = 0;
  std::vector<InterruptionProbeCpu> cpus;
};

/// Busy for `seconds` on each CPU (every CPU of this process when `cpus` is empty), in parallel. Throws
/// std::invalid_argument naming the option for seconds outside [0.05, 60] or a threshold outside
/// [1 us, 1 ms].
InterruptionProbe probe_interruptions(double seconds, const std::vector<int>& cpus,
                                      std::int64_t threshold_ns = 5'000);

/// Runs the probe (blocks for options.seconds). Throws std::invalid_argument naming the option for a rate or
/// duration out of range (rate 1 Hz .. 100 kHz, 0.1 .. 3600 s).
HostProbe probe_host(const HostProbeOptions& options);

/// The kernel's preemption model and where it was read (no probe).
void read_preemption_model(std::string& model, std::string& source);

}  // namespace amb
