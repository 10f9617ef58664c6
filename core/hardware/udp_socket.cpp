#include "core/hardware/udp_socket.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/util/error.hpp"

namespace amb::hardware {

std::int64_t now_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000LL + t.tv_nsec;
}

sockaddr_in ipv4_address(const std::string& key, const std::string& host, int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (port < 0 || port > 65535 || inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1)
    throw ConfigError(key + " = \"" + host + ":" + std::to_string(port) + "\": not an IPv4 address and port");
  return a;
}

std::string to_string(const sockaddr_in& a) {
  char buf[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &a.sin_addr, buf, sizeof(buf));
  return std::string(buf) + ":" + std::to_string(ntohs(a.sin_port));
}

UdpSocket::UdpSocket(const std::string& key, const sockaddr_in& local) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw ConfigError(key + ": cannot open a UDP socket: " + std::strerror(errno));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw ConfigError(key + " = \"" + to_string(local) + "\": cannot bind: " + std::strerror(err));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

UdpSocket::UdpSocket(UdpSocket&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }

UdpSocket& UdpSocket::operator=(UdpSocket&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

void UdpSocket::connect(const std::string& key, const sockaddr_in& peer) {
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&peer), sizeof(peer)) != 0)
    throw ConfigError(key + " = \"" + to_string(peer) + "\": cannot connect: " + std::strerror(errno));
}

sockaddr_in UdpSocket::local_address() const {
  sockaddr_in a{};
  socklen_t n = sizeof(a);
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &n);
  return a;
}

bool UdpSocket::send(const std::uint8_t* data, std::size_t size) noexcept {
  return ::send(fd_, data, size, MSG_DONTWAIT) == static_cast<ssize_t>(size);
}

bool UdpSocket::send_to(const std::uint8_t* data, std::size_t size, const sockaddr_in& to) noexcept {
  return ::sendto(fd_, data, size, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to), sizeof(to)) ==
         static_cast<ssize_t>(size);
}

long UdpSocket::receive(std::uint8_t* data, std::size_t capacity, std::int64_t deadline_ns,
                        sockaddr_in* from) noexcept {
  for (;;) {
    sockaddr_in src{};
    socklen_t n = sizeof(src);
    const ssize_t r =
        ::recvfrom(fd_, data, capacity, MSG_DONTWAIT | MSG_TRUNC, reinterpret_cast<sockaddr*>(&src), &n);
    if (r >= 0) {
      if (from != nullptr) *from = src;
      return static_cast<long>(r);
    }
    // ECONNREFUSED: an ICMP port unreachable for an earlier send (nobody listens yet); keep waiting.
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNREFUSED) return -1;
    const std::int64_t left = deadline_ns - now_ns();
    if (left <= 0) return -1;
    pollfd p{fd_, POLLIN, 0};
    const timespec t{static_cast<time_t>(left / 1000000000LL), static_cast<long>(left % 1000000000LL)};
    ::ppoll(&p, 1, &t, nullptr);
  }
}

}  // namespace amb::hardware
