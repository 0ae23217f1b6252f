#pragma once
// Test helpers for the bindings tests: free loopback UDP ports and a plain UDP socket.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <vector>

namespace exc::hal::test {

/// A port the kernel just handed out on 127.0.0.1 (released again; good enough for tests).
inline std::uint16_t free_udp_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof(address);
  std::uint16_t port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
    port = ntohs(address.sin_port);
  }
  ::close(fd);
  return port;
}

/// A plain UDP socket on 127.0.0.1 to inject crafted datagrams and read what a port sends.
class RawUdpSocket {
 public:
  RawUdpSocket() : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {}
  RawUdpSocket(const RawUdpSocket&) = delete;
  RawUdpSocket& operator=(const RawUdpSocket&) = delete;
  ~RawUdpSocket() { ::close(fd_); }

  bool bind(std::uint16_t port) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(port);
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return ::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
  }

  bool send_to(const std::vector<std::uint8_t>& bytes, std::uint16_t port) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(port);
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&address),
                    sizeof(address)) == static_cast<ssize_t>(bytes.size());
  }

  /// Waits up to 1 s for one datagram.
  bool receive(std::vector<std::uint8_t>& bytes) {
    pollfd descriptor{fd_, POLLIN, 0};
    if (::poll(&descriptor, 1, 1000) != 1) {
      return false;
    }
    bytes.assign(4096, 0);
    const ssize_t got = ::recv(fd_, bytes.data(), bytes.size(), 0);
    if (got < 0) {
      return false;
    }
    bytes.resize(static_cast<std::size_t>(got));
    return true;
  }

 private:
  int fd_;
};

}  // namespace exc::hal::test
