#pragma once
// amb::HostProbe (core/util/host_probe.hpp) as JSON and as lines for a user: used by amb-hostcheck and by
// amb-run's `[run] host_check_s` (host_check.json in the run folder, `host_check` in summary.json).
#include <nlohmann/json.hpp>
#include <string>

#include "core/util/host_probe.hpp"

namespace amb::tools {

/// {rate_hz, seconds, priority, kernel, preemption, preemption_source, steal_s, idle, idle_latency_limit_us,
/// cpus: [{cpu, fifo, wakes,
/// wake_p50_s, wake_p99_s, wake_p999_s, wake_max_s, behind_schedule, behind_schedule_fraction, over_1ms,
/// over_3ms, over_10ms}], damon: [{name, pid, operations, aggregation_s, actions, stop, start}],
/// worst_behind_schedule_fraction, needed_jitter_budget_steps, sustains_999}.
nlohmann::json host_probe_json(const HostProbe& p);

/// A few lines: per CPU the wake-up latency and the misses, then the verdict and the budget, then what the
/// kernel does that a loop waits for (its preemption model, DAMON) and how to change it.
/// Without `with_damon`, the lines of describe_damon are left out (amb-run logs them as warnings).
std::string describe_host_probe(const HostProbe& p, bool with_damon = true);

/// A line per DAMON monitor that is on: what it is and the command that stops it (empty when none is).
std::string describe_damon(const HostProbe& p);

/// {threshold_s, cpus: [{cpu, seconds, gaps, gaps_per_s, lost_fraction, gap_p50_s, gap_p99_s, gap_max_s,
/// over_100us, over_100us_recurrence_s}]}.
nlohmann::json interruption_probe_json(const InterruptionProbe& p);

/// Per CPU: how often and how long a busy thread lost its CPU, and how often the long losses recur.
std::string describe_interruption_probe(const InterruptionProbe& p);

}  // namespace amb::tools
