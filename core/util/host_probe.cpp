#include "core/util/host_probe.hpp"

#include "core/util/cpu_idle_latency.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace amb {

namespace {

std::int64_t monotonic_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000LL + t.tv_nsec;
}

/// Steal time of all CPUs in seconds (the 8th field of /proc/stat's "cpu" line, in USER_HZ ticks).
double steal_s() {
  std::ifstream f("/proc/stat");
  std::string cpu;
  std::uint64_t v[8] = {};
  f >> cpu >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5] >> v[6] >> v[7];
  const long hz = sysconf(_SC_CLK_TCK);
  return f && hz > 0 ? static_cast<double>(v[7]) / static_cast<double>(hz) : 0.0;
}

std::string first_line(const char* path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  return line;
}

std::string first_line(const std::filesystem::path& path) { return first_line(path.c_str()); }

/// A whole line of decimal digits (with an optional leading '-') as a number; `otherwise` for anything else.
long whole_number_or(const std::string& s, long otherwise) {
  if (s.empty()) return otherwise;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  return errno == 0 && end != s.c_str() && *end == '\0' ? v : otherwise;
}

void pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

void run_cpu(HostProbeCpu& out, const HostProbeOptions& o) {
  pin_to(out.cpu);
  sched_param p{};
  p.sched_priority = o.priority;
  out.fifo = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
  const auto period = static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz));
  const std::int64_t start = monotonic_ns() + 10'000'000LL;
  const std::int64_t end = start + static_cast<std::int64_t>(std::llround(o.seconds * 1e9));
  for (std::int64_t deadline = start; deadline < end; deadline += period) {
    timespec ts{};
    ts.tv_sec = deadline / 1000000000LL;
    ts.tv_nsec = deadline % 1000000000LL;
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    const std::int64_t late = monotonic_ns() - deadline;
    out.wake.record(late);
    if (late > period) {
      ++out.behind_schedule;
      deadline += (late / period) * period;  // as the rig's loop does: the schedule slips, no catch-up burst
    }
    out.over_1ms += late > 1'000'000 ? 1 : 0;
    out.over_3ms += late > 3'000'000 ? 1 : 0;
    out.over_10ms += late > 10'000'000 ? 1 : 0;
  }
}

void run_busy(InterruptionProbeCpu& out, std::int64_t threshold_ns) {
  pin_to(out.cpu);
  std::vector<std::int64_t> big;  // when each gap over 100 us began
  big.reserve(65536);
  const std::int64_t start = monotonic_ns();
  const std::int64_t end = start + static_cast<std::int64_t>(std::llround(out.seconds * 1e9));
  for (std::int64_t prev = start; prev < end;) {
    const std::int64_t now = monotonic_ns();
    const std::int64_t gap = now - prev;
    if (gap > threshold_ns) {
      out.gaps.record(gap);
      out.lost_ns += gap;
      if (gap > 100'000) {
        ++out.over_100us;
        if (big.size() < big.capacity()) big.push_back(prev);
      }
    }
    prev = now;
  }
  if (big.size() >= 3) {
    std::vector<std::int64_t> between(big.size() - 1);
    for (std::size_t i = 1; i < big.size(); ++i) between[i - 1] = big[i] - big[i - 1];
    std::nth_element(between.begin(), between.begin() + static_cast<std::ptrdiff_t>(between.size() / 2),
                     between.end());
    out.recurrence_ns = between[between.size() / 2];
  }
}

std::vector<int> cpus_or_all(const std::vector<int>& cpus) {
  if (!cpus.empty()) return cpus;
  std::vector<int> all;
  cpu_set_t set;
  CPU_ZERO(&set);
  sched_getaffinity(0, sizeof set, &set);
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) all.push_back(c);
  return all;
}

}  // namespace

InterruptionProbe probe_interruptions(double seconds, const std::vector<int>& cpus, std::int64_t threshold_ns) {
  if (!(seconds >= 0.05 && seconds <= 60.0))
    throw std::invalid_argument("interruption seconds = " + std::to_string(seconds) + ": must be in [0.05, 60]");
  if (threshold_ns < 1'000 || threshold_ns > 1'000'000)
    throw std::invalid_argument("interruption threshold = " + std::to_string(threshold_ns) +
                                " ns: must be in [1000, 1000000]");
  InterruptionProbe out;
  out.threshold_ns = threshold_ns;
  for (int c : cpus_or_all(cpus)) {
    InterruptionProbeCpu cpu;
    cpu.cpu = c;
    cpu.seconds = seconds;
    out.cpus.push_back(cpu);
  }
  std::vector<std::thread> threads;
  threads.reserve(out.cpus.size());
  for (InterruptionProbeCpu& c : out.cpus) threads.emplace_back(run_busy, std::ref(c), threshold_ns);
  for (std::thread& t : threads) t.join();
  return out;
}

void read_preemption_model(std::string& model, std::string& source) {
  const std::string version = first_line("/proc/sys/kernel/version");
  if (version.find("PREEMPT_RT") != std::string::npos || first_line("/sys/kernel/realtime") == "1") {
    model = "rt";
    source = "the kernel is PREEMPT_RT";
    return;
  }
  // PREEMPT_DYNAMIC: debugfs lists the modes with the current one in parentheses.
  const std::string modes = first_line("/sys/kernel/debug/sched/preempt");
  if (const auto open = modes.find('('); open != std::string::npos) {
    model = modes.substr(open + 1, modes.find(')', open) - open - 1);
    source = "/sys/kernel/debug/sched/preempt";
    return;
  }
  // The boot log says it too ("Dynamic Preempt: none"); /dev/kmsg, read without blocking, needs root.
  const int fd = open("/dev/kmsg", O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd >= 0) {
    char buf[8192];
    for (;;) {
      const ssize_t n = read(fd, buf, sizeof buf - 1);
      if (n < 0 && errno == EPIPE) continue;  // a record overwritten while reading: go on
      if (n <= 0) break;
      buf[n] = '\0';
      const std::string rec(buf);
      const std::string tag = "Dynamic Preempt: ";
      if (const auto at = rec.find(tag); at != std::string::npos) {
        model = rec.substr(at + tag.size());
        model.erase(model.find_last_not_of(" \n") + 1);
        source = "the kernel log (\"Dynamic Preempt\")";
        close(fd);
        return;
      }
    }
    close(fd);
  }
  if (version.find("PREEMPT_DYNAMIC") != std::string::npos) {
    model = "unknown";
    source = "PREEMPT_DYNAMIC, mode not readable (debugfs and the kernel log closed to this process)";
  } else if (version.find("PREEMPT") != std::string::npos) {
    model = "full";
    source = "/proc/sys/kernel/version";
  } else {
    model = "unknown";
    source = "/proc/sys/kernel/version";
  }
}

std::vector<KernelMemoryMonitor> read_damon_monitors(const std::string& kdamonds_dir,
                                                     const std::string& modules_dir) {
  namespace fs = std::filesystem;
  std::vector<KernelMemoryMonitor> out;
  std::error_code ec;
  // kdamonds/0, kdamonds/1, ... (nr_kdamonds beside them), each with state, pid and contexts/N.
  std::vector<fs::path> kdamonds;
  for (fs::directory_iterator it(kdamonds_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (!n.empty() && n.find_first_not_of("0123456789") == std::string::npos) kdamonds.push_back(it->path());
  }
  std::sort(kdamonds.begin(), kdamonds.end());
  for (const fs::path& k : kdamonds) {
    if (first_line(k / "state") != "on") continue;
    KernelMemoryMonitor m;
    m.name = "kdamond " + k.filename().string();
    m.pid = std::max(-1L, whole_number_or(first_line(k / "pid"), -1));
    const fs::path ctx = k / "contexts" / "0";
    m.operations = first_line(ctx / "operations");
    const long aggr_us = whole_number_or(first_line(ctx / "monitoring_attrs" / "intervals" / "aggr_us"), 0);
    m.aggregation_s = 1e-6 * static_cast<double>(std::max(0L, aggr_us));
    std::vector<fs::path> schemes;
    for (fs::directory_iterator it(ctx / "schemes", ec), end; !ec && it != end; it.increment(ec))
      if (fs::exists(it->path() / "action")) schemes.push_back(it->path());
    ec.clear();
    std::sort(schemes.begin(), schemes.end());
    for (const fs::path& s : schemes) m.actions.push_back(first_line(s / "action"));
    m.stop_path = (k / "state").string();
    m.stop_value = "off";
    m.start_value = "on";
    out.push_back(std::move(m));
  }
  // The modules: their thread is a kdamond too, and their parameters say what they do.
  for (const char* module : {"damon_reclaim", "damon_lru_sort"}) {
    const fs::path params = fs::path(modules_dir) / module / "parameters";
    if (first_line(params / "enabled") != "Y") continue;
    KernelMemoryMonitor m;
    m.name = module;
    m.pid = std::max(-1L, whole_number_or(first_line(params / "kdamond_pid"), -1));
    m.operations = "paddr";
    const long aggr_us = whole_number_or(first_line(params / "aggr_interval"), 0);
    m.aggregation_s = 1e-6 * static_cast<double>(std::max(0L, aggr_us));
    m.actions.push_back(std::string(module) == "damon_reclaim" ? "pageout" : "lru_prio");
    m.stop_path = (params / "enabled").string();
    m.stop_value = "N";
    m.start_value = "Y";
    out.push_back(std::move(m));
  }
  return out;
}

double HostProbe::worst_behind_fraction() const {
  double worst = 0.0;
  for (const HostProbeCpu& c : cpus)
    if (c.wake.count() > 0)
      worst = std::max(worst, static_cast<double>(c.behind_schedule) / static_cast<double>(c.wake.count()));
  return worst;
}

std::int64_t HostProbe::needed_jitter_budget_steps() const {
  std::int64_t worst = 0;
  for (const HostProbeCpu& c : cpus) worst = std::max(worst, c.wake.quantile_ns(0.999));
  const double period_ns = 1e9 / options.rate_hz;
  return static_cast<std::int64_t>(std::ceil(static_cast<double>(worst) / period_ns)) + 1;
}

HostProbe probe_host(const HostProbeOptions& options) {
  if (!(options.rate_hz >= 1.0 && options.rate_hz <= 100000.0))
    throw std::invalid_argument("rate_hz = " + std::to_string(options.rate_hz) + ": must be in [1, 100000]");
  if (!(options.seconds >= 0.1 && options.seconds <= 3600.0))
    throw std::invalid_argument("seconds = " + std::to_string(options.seconds) + ": must be in [0.1, 3600]");
  if (options.priority < 1 || options.priority > 98)
    throw std::invalid_argument("priority = " + std::to_string(options.priority) + ": must be in [1, 98]");
  HostProbe out;
  out.options = options;
  const std::vector<int> cpus = cpus_or_all(options.cpus);
  out.cpus.resize(cpus.size());
  for (std::size_t i = 0; i < cpus.size(); ++i) out.cpus[i].cpu = cpus[i];
  out.kernel = first_line("/proc/sys/kernel/osrelease") + " " + first_line("/proc/sys/kernel/version");
  read_preemption_model(out.preemption, out.preemption_source);
  const CpuIdleLatencyRequest idle(options.idle_latency_us);
  out.idle = idle.describe();
  out.idle_latency_limit_us = current_cpu_idle_latency_us();
  out.damon = read_damon_monitors();
  const double steal0 = steal_s();
  std::vector<std::thread> threads;
  threads.reserve(out.cpus.size());
  for (HostProbeCpu& c : out.cpus) threads.emplace_back(run_cpu, std::ref(c), std::cref(options));
  for (std::thread& t : threads) t.join();
  out.steal_s = steal_s() - steal0;
  return out;
}

}  // namespace amb
