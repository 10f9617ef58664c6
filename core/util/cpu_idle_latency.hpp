#pragma once
// How deep a CPU may sleep while idle, asked of the kernel's PM QoS (the CPU latency request,
// /dev/cpu_dma_latency): the longest wake-up from an idle state we accept, in microseconds. 0 keeps idle
// CPUs in their polling state, so a timer or a packet wakes a real-time thread without the CPU (in a VM:
// the vCPU, through the hypervisor) first coming out of a halt. That is what cyclictest asks for by default.
//
//   amb::CpuIdleLatencyRequest hold(0);   // idle CPUs poll while `hold` lives
//   if (!hold.active()) spdlog::warn("{}", hold.describe());
//
// The request is the kernel's: it counts while the file descriptor is open and ends when it closes, also
// when the process dies, so a crash never leaves a host polling. It applies to every CPU (the smallest
// request of all open ones wins). A polling idle CPU is not a spinning thread: it runs only when no task
// is runnable, so it starves nobody and the real-time throttle does not count it; it costs the power (or,
// in a VM, the host CPU time) of never halting.
#include <string>

namespace amb {

class CpuIdleLatencyRequest {
 public:
  /// latency_us < 0: no request. Otherwise opens /dev/cpu_dma_latency and writes the value; on failure (no
  /// such device, no permission) the request is inactive and describe() says why. Never throws.
  explicit CpuIdleLatencyRequest(int latency_us) noexcept;
  ~CpuIdleLatencyRequest();
  CpuIdleLatencyRequest(const CpuIdleLatencyRequest&) = delete;
  CpuIdleLatencyRequest& operator=(const CpuIdleLatencyRequest&) = delete;

  bool active() const noexcept { return fd_ >= 0; }
  /// What it did, for a log line: "idle CPUs polling (PM QoS CPU latency 0 us)" or why not.
  const std::string& describe() const noexcept { return what_; }

 private:
  int fd_ = -1;
  std::string what_;
};

/// The kernel's CPU latency limit in effect now (the smallest open request), in us, or -1 when the device
/// cannot be read. 2000000000 (the kernel's "no constraint") when nobody asks.
long current_cpu_idle_latency_us() noexcept;

}  // namespace amb
