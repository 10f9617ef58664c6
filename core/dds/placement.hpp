#pragma once
// Where a process runs and at which scheduling, from the experiment's `[run.placement.<process>]`
// (experiment::Placement). Two steps, because the threads a process creates inherit the creator's CPU set
// and policy at the moment they are created:
//
//   RigApp(...) {
//     dds::place_process(e, "rig");   // first: CPU set for the process, the main thread at dds_priority,
//     ... participants, log publisher // so Fast DDS's threads and our own are created there
//   }
//   run() { ... dds::enter_loop_priority(e, "rig"); loop ... }   // the loop thread above them
//
// Without an entry (or with policy = "other") nothing changes: the default time sharing on every CPU.
// Without the privilege (no CAP_SYS_NICE, no RLIMIT_RTPRIO), SCHED_FIFO is refused: a realtime process
// then says so once and runs at the default policy, and amb-run's report shows what the loops achieved.
#include <string>

#include "core/experiment/experiment.hpp"

namespace amb::dds {

/// Applies the process's CPU set (sched_setaffinity), the calling thread's policy at dds_priority, a 1 ns
/// timer slack and, for a real-time policy, locks the pages mapped so far. Returns what it did, for the log.
/// Configure step (not real-time safe). Never throws.
std::string place_process(const experiment::Experiment& e, const std::string& process) noexcept;

/// Raises the calling thread (the loop) to the process's loop priority. Returns what it did. Configure step.
std::string enter_loop_priority(const experiment::Experiment& e, const std::string& process) noexcept;

}  // namespace amb::dds
