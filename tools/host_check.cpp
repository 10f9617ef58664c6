#include "tools/host_check.hpp"

#include <cstdio>
#include <sstream>

namespace amb::tools {

namespace {
constexpr double kOnScheduleTarget = 0.001;  // at most 0.1 % of wake-ups behind schedule (issue's 99.9 %)
double s(std::int64_t ns) { return 1e-9 * static_cast<double>(ns); }
}  // namespace

nlohmann::json host_probe_json(const HostProbe& p) {
  nlohmann::json cpus = nlohmann::json::array();
  for (const HostProbeCpu& c : p.cpus) {
    const double n = static_cast<double>(c.wake.count());
    cpus.push_back({{"cpu", c.cpu},
                    {"fifo", c.fifo},
                    {"wakes", c.wake.count()},
                    {"wake_p50_s", s(c.wake.quantile_ns(0.5))},
                    {"wake_p99_s", s(c.wake.quantile_ns(0.99))},
                    {"wake_p999_s", s(c.wake.quantile_ns(0.999))},
                    {"wake_max_s", s(c.wake.max_ns())},
                    {"behind_schedule", c.behind_schedule},
                    {"behind_schedule_fraction", n > 0 ? static_cast<double>(c.behind_schedule) / n : 0.0},
                    {"over_1ms", c.over_1ms},
                    {"over_3ms", c.over_3ms},
                    {"over_10ms", c.over_10ms}});
  }
  nlohmann::json damon = nlohmann::json::array();
  for (const KernelMemoryMonitor& m : p.damon)
    damon.push_back({{"name", m.name},
                     {"pid", m.pid},
                     {"operations", m.operations},
                     {"aggregation_s", m.aggregation_s},
                     {"actions", m.actions},
                     {"stop", "echo " + m.stop_value + " > " + m.stop_path},
                     {"start", "echo " + m.start_value + " > " + m.stop_path}});
  return {{"rate_hz", p.options.rate_hz},
          {"seconds", p.options.seconds},
          {"priority", p.options.priority},
          {"kernel", p.kernel},
          {"preemption", p.preemption},
          {"preemption_source", p.preemption_source},
          {"steal_s", p.steal_s},
          {"idle", p.idle},
          {"idle_latency_limit_us", p.idle_latency_limit_us},
          {"cpus", cpus},
          {"damon", damon},
          {"worst_behind_schedule_fraction", p.worst_behind_fraction()},
          {"needed_jitter_budget_steps", p.needed_jitter_budget_steps()},
          {"sustains_999", p.worst_behind_fraction() <= kOnScheduleTarget}};
}

std::string describe_host_probe(const HostProbe& p, bool with_damon) {
  std::ostringstream o;
  char line[512];
  std::snprintf(line, sizeof line, "host check: a bare periodic thread per CPU at %.0f Hz for %.1f s (kernel preemption: %s, from %s; steal %.3f s)\n",
                p.options.rate_hz, p.options.seconds, p.preemption.c_str(), p.preemption_source.c_str(), p.steal_s);
  o << line;
  o << "  idle CPUs: " << p.idle << "; the kernel's CPU latency limit "
    << (p.idle_latency_limit_us < 0 ? std::string("not readable")
        : p.idle_latency_limit_us >= 2000000000L ? std::string("none (idle CPUs may halt)")
                                                  : std::to_string(p.idle_latency_limit_us) + " us")
    << "\n";
  for (const HostProbeCpu& c : p.cpus) {
    const double n = static_cast<double>(c.wake.count());
    std::snprintf(line, sizeof line,
                  "  cpu %d (%s): wake-up late p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.2f ms; behind schedule "
                  "%.3f %% (%llu of %llu); late > 1 ms %llu, > 3 ms %llu, > 10 ms %llu\n",
                  c.cpu, c.fifo ? "SCHED_FIFO" : "SCHED_OTHER: FIFO refused", 1e6 * s(c.wake.quantile_ns(0.5)),
                  1e6 * s(c.wake.quantile_ns(0.99)), 1e6 * s(c.wake.quantile_ns(0.999)), 1e3 * s(c.wake.max_ns()),
                  n > 0 ? 100.0 * static_cast<double>(c.behind_schedule) / n : 0.0,
                  static_cast<unsigned long long>(c.behind_schedule), static_cast<unsigned long long>(c.wake.count()),
                  static_cast<unsigned long long>(c.over_1ms), static_cast<unsigned long long>(c.over_3ms),
                  static_cast<unsigned long long>(c.over_10ms));
    o << line;
  }
  const bool ok = p.worst_behind_fraction() <= kOnScheduleTarget;
  std::snprintf(line, sizeof line,
                "  %s: %.3f %% of an empty loop's wake-ups behind schedule at worst (target at most 0.1 %%); a "
                "playout buffer for its own stalls needs %lld samples of jitter budget at this rate\n",
                ok ? "sustains 99.9 % on schedule" : "does NOT sustain 99.9 % on schedule",
                100.0 * p.worst_behind_fraction(), static_cast<long long>(p.needed_jitter_budget_steps()));
  o << line;
  if (p.preemption == "none" || p.preemption == "voluntary")
    o << "  the kernel does not preempt a task inside a system call (preemption \"" << p.preemption
      << "\"): a real-time thread waits for it, whatever its priority; boot with preempt=full (or a PREEMPT_RT "
         "kernel) for real time\n";
  if (with_damon) o << describe_damon(p);
  return o.str();
}

std::string describe_damon(const HostProbe& p) {
  std::ostringstream o;
  char line[128];
  for (const KernelMemoryMonitor& m : p.damon) {
    std::string actions;
    for (const std::string& a : m.actions) actions += (actions.empty() ? "" : ", ") + a;
    o << "  DAMON is on (" << m.name << (m.pid > 0 ? ", kernel thread " + std::to_string(m.pid) : std::string())
      << (m.operations.empty() ? std::string() : ", " + m.operations)
      << (actions.empty() ? std::string(", no scheme") : ", schemes: " + actions);
    if (m.aggregation_s > 0) {
      std::snprintf(line, sizeof line, ", aggregation every %.3g s", m.aggregation_s);
      o << line;
    }
    o << "): its kernel thread can hold a CPU for milliseconds at every aggregation, and a loop on that CPU "
         "waits for it; for a real-time run stop it (as root): echo "
      << m.stop_value << " > " << m.stop_path << " (echo " << m.start_value << " starts it again)\n";
  }
  return o.str();
}

nlohmann::json interruption_probe_json(const InterruptionProbe& p) {
  nlohmann::json cpus = nlohmann::json::array();
  for (const InterruptionProbeCpu& c : p.cpus) {
    const bool any = c.gaps.count() > 0;
    cpus.push_back({{"cpu", c.cpu},
                    {"seconds", c.seconds},
                    {"gaps", c.gaps.count()},
                    {"gaps_per_s", static_cast<double>(c.gaps.count()) / c.seconds},
                    {"lost_fraction", s(c.lost_ns) / c.seconds},
                    {"gap_p50_s", any ? s(c.gaps.quantile_ns(0.5)) : 0.0},
                    {"gap_p99_s", any ? s(c.gaps.quantile_ns(0.99)) : 0.0},
                    {"gap_max_s", any ? s(c.gaps.max_ns()) : 0.0},
                    {"over_100us", c.over_100us},
                    {"over_100us_recurrence_s", s(c.recurrence_ns)}});
  }
  return {{"threshold_s", s(p.threshold_ns)}, {"cpus", cpus}};
}

std::string describe_interruption_probe(const InterruptionProbe& p) {
  std::ostringstream o;
  char line[512];
  std::snprintf(line, sizeof line,
                "interruptions: a busy thread per CPU (SCHED_OTHER) reading the clock; a gap over %.0f us is "
                "time the CPU was taken from it (interrupts, kernel threads, other tasks, the hypervisor)\n",
                1e6 * s(p.threshold_ns));
  o << line;
  for (const InterruptionProbeCpu& c : p.cpus) {
    const bool any = c.gaps.count() > 0;
    std::snprintf(line, sizeof line,
                  "  cpu %d: %.0f gaps per s, %.2f %% of the time lost; gap p50 %.1f us, p99 %.1f us, max %.2f ms; "
                  "%llu over 100 us",
                  c.cpu, static_cast<double>(c.gaps.count()) / c.seconds, 100.0 * s(c.lost_ns) / c.seconds,
                  any ? 1e6 * s(c.gaps.quantile_ns(0.5)) : 0.0, any ? 1e6 * s(c.gaps.quantile_ns(0.99)) : 0.0,
                  any ? 1e3 * s(c.gaps.max_ns()) : 0.0, static_cast<unsigned long long>(c.over_100us));
    o << line;
    if (c.recurrence_ns > 0) {
      std::snprintf(line, sizeof line, ", recurring every %.2f ms (median)", 1e3 * s(c.recurrence_ns));
      o << line;
    }
    o << "\n";
  }
  return o.str();
}

}  // namespace amb::tools
