#pragma once
// Open a CAN port from a binding string (command line / configuration).
#include <memory>
#include <string>
#include <string_view>

#include "exc/hal/can_port.hpp"
#include "exc/hal/clock.hpp"

namespace exc::hal {

struct CanPortOpenResult {
  std::unique_ptr<CanPort> port;  ///< null on failure
  std::string error;              ///< why it failed (names the binding string); empty on success
};

/// Binding strings:
///   "socketcan:IFNAME"                              SocketCanPort on IFNAME (e.g. vcan0, can0)
///   "udp:LOCALPORT:REMOTEPORT"                      UdpTunnelPort 127.0.0.1:LOCAL ->
///   127.0.0.1:REMOTE "udp:127.0.0.1:LOCALPORT:127.0.0.1:REMOTEPORT"  the same with explicit
///   loopback addresses
/// Ports are decimal 1..65535; addresses must be IPv4 loopback (127.0.0.0/8). The in-memory bus is
/// not opened here (the lockstep simulator creates it directly). `clock` must outlive the port.
/// Configuration time: allocates, never throws.
[[nodiscard]] CanPortOpenResult open_can_port(std::string_view binding, const Clock& clock);

}  // namespace exc::hal
