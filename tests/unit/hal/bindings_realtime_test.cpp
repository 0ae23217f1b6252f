// The real-time contract of the UDP tunnel: send() and receive() allocate nothing.
#include <gtest/gtest.h>

#include "bindings_test_support.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/udp_tunnel_port.hpp"
#include "exc/test/allocation_counter.hpp"

namespace exc::hal {
namespace {

TEST(UdpTunnelRealtime, SendAndReceiveDoNotAllocate) {
  MonotonicClock clock;
  const std::uint16_t a = test::free_udp_port();
  const std::uint16_t b = test::free_udp_port();
  UdpTunnelConfig left_config;
  left_config.local_port = a;
  left_config.remote_port = b;
  UdpTunnelConfig right_config;
  right_config.local_port = b;
  right_config.remote_port = a;
  auto left = UdpTunnelPort::open(left_config, clock);
  auto right = UdpTunnelPort::open(right_config, clock);
  ASSERT_TRUE(left.port && right.port);
  CanFrame frame;
  frame.id = 0x181;
  frame.dlc = 8;
  CanFrame got;
  int received = 0;
  {
    exc::test::AllocationGuard guard;
    for (int i = 0; i < 1000; ++i) {
      frame.data[0] = static_cast<std::uint8_t>(i);
      if (left.port->send(frame) != SendStatus::Ok) {
        break;
      }
      if (right.port->receive(got, clock.now_ns() + 1'000'000'000) == ReceiveStatus::Frame &&
          got.data[0] == frame.data[0]) {
        ++received;
      }
      (void)right.port->counters();
      (void)right.port->tunnel_counters();
      (void)right.port->bus_state();
    }
    EXPECT_EQ(guard.allocations(), 0U);
  }
  EXPECT_EQ(received, 1000);
}

}  // namespace
}  // namespace exc::hal
