#include "core/dds/placement.hpp"

#include <errno.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include <cstring>
#include <memory>

#include "core/util/cpu_idle_latency.hpp"

namespace amb::dds {

namespace {

const experiment::Placement* find(const experiment::Experiment& e, const std::string& process) {
  const auto it = e.run.placement.find(process);
  return it == e.run.placement.end() ? nullptr : &it->second;
}

int policy_of(const std::string& name) {
  return name == "fifo" ? SCHED_FIFO : name == "rr" ? SCHED_RR : SCHED_OTHER;
}

std::string set_policy(const experiment::Placement& p, int priority) {
  sched_param sp{};
  const int policy = policy_of(p.policy);
  sp.sched_priority = policy == SCHED_OTHER ? 0 : priority;
  if (sched_setscheduler(0, policy, &sp) != 0)
    return std::string("SCHED_OTHER (") + (policy == SCHED_FIFO ? "SCHED_FIFO" : "SCHED_RR") +
           " refused: " + std::strerror(errno) + ")";
  return policy == SCHED_OTHER
             ? std::string("SCHED_OTHER")
             : (policy == SCHED_FIFO ? "SCHED_FIFO " : "SCHED_RR ") + std::to_string(priority);
}

}  // namespace

std::string place_process(const experiment::Experiment& e, const std::string& process) noexcept {
  try {
    const experiment::Placement* p = find(e, process);
    if (p == nullptr) return "default scheduling, every CPU";
    std::string what;
    if (!p->cpus.empty()) {
      cpu_set_t set;
      CPU_ZERO(&set);
      std::string list;
      for (int c : p->cpus) {
        CPU_SET(c, &set);
        list += (list.empty() ? "" : ",") + std::to_string(c);
      }
      what = sched_setaffinity(0, sizeof(set), &set) == 0
                 ? "CPUs " + list
                 : "every CPU (CPUs " + list + " refused: " + std::strerror(errno) + ")";
    } else {
      what = "every CPU";
    }
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    if (p->idle_latency_us >= 0) {
      // Held for the process's life: the kernel drops the request when the process exits or dies.
      static std::unique_ptr<CpuIdleLatencyRequest> idle;
      idle = std::make_unique<CpuIdleLatencyRequest>(p->idle_latency_us);
      what += "; " + idle->describe();
    }
    what += "; Fast DDS and service threads " + set_policy(*p, p->dds_priority);
    if (p->policy != "other") {
      what += mlockall(MCL_CURRENT) == 0 ? "; memory locked"
                                         : std::string("; memory not locked (") + std::strerror(errno) + ")";
    }
    return what;
  } catch (...) {
    return "placement failed";
  }
}

std::string enter_loop_priority(const experiment::Experiment& e, const std::string& process) noexcept {
  try {
    const experiment::Placement* p = find(e, process);
    if (p == nullptr) return "SCHED_OTHER (no placement)";
    return set_policy(*p, p->priority);
  } catch (...) {
    return "unknown";
  }
}

}  // namespace amb::dds
