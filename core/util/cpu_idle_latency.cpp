#include "core/util/cpu_idle_latency.hpp"

#include <errno.h>
#include <fcntl.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>

namespace amb {

namespace {
constexpr const char* kDevice = "/dev/cpu_dma_latency";
}

CpuIdleLatencyRequest::CpuIdleLatencyRequest(int latency_us) noexcept {
  try {
    if (latency_us < 0) {
      what_ = "no idle latency request";
      return;
    }
    const int fd = ::open(kDevice, O_WRONLY | O_CLOEXEC);
    if (fd < 0) {
      what_ = std::string("idle latency request refused (") + kDevice + ": " + std::strerror(errno) + ")";
      return;
    }
    const std::int32_t value = latency_us;
    if (::write(fd, &value, sizeof value) != static_cast<ssize_t>(sizeof value)) {
      what_ = std::string("idle latency request refused (write ") + kDevice + ": " + std::strerror(errno) + ")";
      ::close(fd);
      return;
    }
    fd_ = fd;
    what_ = latency_us == 0 ? "idle CPUs polling (PM QoS CPU latency 0 us)"
                            : "idle CPUs wake within " + std::to_string(latency_us) + " us (PM QoS CPU latency)";
  } catch (...) {
    what_ = "idle latency request failed";
  }
}

CpuIdleLatencyRequest::~CpuIdleLatencyRequest() {
  if (fd_ >= 0) ::close(fd_);
}

long current_cpu_idle_latency_us() noexcept {
  const int fd = ::open(kDevice, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return -1;
  std::int32_t value = 0;
  const ssize_t n = ::read(fd, &value, sizeof value);
  ::close(fd);
  return n == static_cast<ssize_t>(sizeof value) ? static_cast<long>(value) : -1;
}

}  // namespace amb
