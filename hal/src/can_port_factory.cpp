#include "exc/hal/can_port_factory.hpp"

#include <charconv>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "exc/hal/socketcan_port.hpp"
#include "exc/hal/udp_tunnel_port.hpp"

namespace exc::hal {

namespace {

constexpr std::string_view kUsage =
    "expected 'socketcan:IFNAME', 'udp:LOCALPORT:REMOTEPORT' or "
    "'udp:127.0.0.1:LOCALPORT:127.0.0.1:REMOTEPORT'";

std::vector<std::string_view> split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = text.find(separator, start);
    if (end == std::string_view::npos) {
      parts.push_back(text.substr(start));
      return parts;
    }
    parts.push_back(text.substr(start, end - start));
    start = end + 1;
  }
}

std::optional<std::uint16_t> parse_port(std::string_view text) {
  if (text.empty() || text.size() > 5) {
    return std::nullopt;
  }
  unsigned int value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc{} || end != text.data() + text.size() || value == 0 || value > 65535U) {
    return std::nullopt;
  }
  return static_cast<std::uint16_t>(value);
}

bool valid_interface_name(std::string_view name) {
  if (name.empty() || name.size() > 15) {
    return false;
  }
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) {
      return false;
    }
  }
  return true;
}

CanPortOpenResult failure(std::string_view binding, std::string_view why) {
  CanPortOpenResult result;
  result.error = "CAN binding '" + std::string(binding) + "': " + std::string(why);
  return result;
}

}  // namespace

CanPortOpenResult open_can_port(std::string_view binding, const Clock& clock) {
  const std::vector<std::string_view> parts = split(binding, ':');
  if (parts[0] == "socketcan") {
    if (parts.size() != 2 || !valid_interface_name(parts[1])) {
      return failure(binding,
                     "interface name must be 1..15 characters of [A-Za-z0-9_.-], e.g. "
                     "'socketcan:vcan0'");
    }
    SocketCanPort::OpenResult opened = SocketCanPort::open(parts[1], clock);
    if (!opened.port) {
      return failure(binding, opened.error);
    }
    return CanPortOpenResult{std::move(opened.port), {}};
  }
  if (parts[0] == "udp") {
    UdpTunnelConfig config;
    std::string_view local_port;
    std::string_view remote_port;
    if (parts.size() == 3) {
      local_port = parts[1];
      remote_port = parts[2];
    } else if (parts.size() == 5) {
      config.local_address = std::string(parts[1]);
      local_port = parts[2];
      config.remote_address = std::string(parts[3]);
      remote_port = parts[4];
    } else {
      return failure(binding, kUsage);
    }
    const std::optional<std::uint16_t> local = parse_port(local_port);
    const std::optional<std::uint16_t> remote = parse_port(remote_port);
    if (!local) {
      return failure(binding, "local port '" + std::string(local_port) + "' is not in 1..65535");
    }
    if (!remote) {
      return failure(binding, "remote port '" + std::string(remote_port) + "' is not in 1..65535");
    }
    config.local_port = *local;
    config.remote_port = *remote;
    UdpTunnelPort::OpenResult opened = UdpTunnelPort::open(config, clock);
    if (!opened.port) {
      return failure(binding, opened.error);
    }
    return CanPortOpenResult{std::move(opened.port), {}};
  }
  return failure(binding, kUsage);
}

}  // namespace exc::hal
