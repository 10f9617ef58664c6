#pragma once
// A UDP socket (IPv4), RAII over the file descriptor. Opening, binding and connecting may throw; sending and
// receiving are REAL-TIME SAFE: non-blocking calls and a receive bounded by an absolute CLOCK_MONOTONIC
// deadline (ppoll), no allocation, no exception.
#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace amb::hardware {

/// An IPv4 address from "dotted quad" and a port; throws ConfigError naming `key`.
sockaddr_in ipv4_address(const std::string& key, const std::string& host, int port);
std::string to_string(const sockaddr_in& a);

class UdpSocket {
 public:
  UdpSocket() = default;
  /// A non-blocking socket bound to `local`. Throws ConfigError naming `key` when the bind fails.
  UdpSocket(const std::string& key, const sockaddr_in& local);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& o) noexcept;
  UdpSocket& operator=(UdpSocket&& o) noexcept;

  /// Only datagrams from `peer` are received, and send() goes there. Throws ConfigError naming `key`.
  void connect(const std::string& key, const sockaddr_in& peer);
  /// The bound address (the port the kernel chose for port 0).
  sockaddr_in local_address() const;
  bool is_open() const noexcept { return fd_ >= 0; }

  /// Connected socket: one datagram. False when the kernel refused it. REAL-TIME SAFE.
  bool send(const std::uint8_t* data, std::size_t size) noexcept;
  /// One datagram to `to` (unconnected socket). REAL-TIME SAFE.
  bool send_to(const std::uint8_t* data, std::size_t size, const sockaddr_in& to) noexcept;
  /// One datagram, waiting until `deadline_ns` (CLOCK_MONOTONIC; in the past: do not wait). Returns its size,
  /// or -1 when none came by the deadline. `from` (optional) receives the sender. A datagram longer than
  /// `capacity` is truncated and reported with its full length. REAL-TIME SAFE.
  long receive(std::uint8_t* data, std::size_t capacity, std::int64_t deadline_ns,
               sockaddr_in* from = nullptr) noexcept;

 private:
  int fd_ = -1;
};

/// CLOCK_MONOTONIC in ns. REAL-TIME SAFE.
std::int64_t now_ns() noexcept;

}  // namespace amb::hardware
