// SocketCanPort on the host: opening fails cleanly, with a message, when the kernel has no CAN
// (this project's machines) or the interface is missing. The real exchange runs in tests/uml/.
#include <linux/can.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

#include <gtest/gtest.h>

#include "exc/hal/can_port_factory.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/socketcan_port.hpp"

namespace exc::hal {
namespace {

// True when this kernel refuses AF_CAN sockets.
bool kernel_lacks_can() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd >= 0) {
    ::close(fd);
    return false;
  }
  return errno == EAFNOSUPPORT;
}

TEST(SocketCanOpen, FailsWithAMessageWhenUnavailable) {
  MonotonicClock clock;
  SocketCanPort::OpenResult opened = SocketCanPort::open("vcan0", clock);
  if (kernel_lacks_can()) {
    EXPECT_FALSE(opened.port);
    EXPECT_NE(opened.error.find("no CAN support"), std::string::npos) << opened.error;
    EXPECT_NE(opened.error.find("socket(PF_CAN"), std::string::npos) << opened.error;
  } else if (!opened.port) {
    EXPECT_FALSE(opened.error.empty());  // CAN present but no vcan0 here
  }
}

TEST(SocketCanOpen, MissingInterfaceIsReported) {
  MonotonicClock clock;
  SocketCanPort::OpenResult opened = SocketCanPort::open("excnosuchcan9", clock);
  EXPECT_FALSE(opened.port);
  if (!kernel_lacks_can()) {
    EXPECT_NE(opened.error.find("if_nametoindex"), std::string::npos) << opened.error;
    EXPECT_NE(opened.error.find("excnosuchcan9"), std::string::npos) << opened.error;
  }
  EXPECT_FALSE(opened.error.empty());
}

TEST(SocketCanOpen, RefusesBadInterfaceNames) {
  MonotonicClock clock;
  SocketCanPort::OpenResult opened = SocketCanPort::open("", clock);
  EXPECT_FALSE(opened.port);
  EXPECT_NE(opened.error.find("1..15"), std::string::npos) << opened.error;
  opened = SocketCanPort::open("sixteen-chars-xx", clock);
  EXPECT_FALSE(opened.port);
  EXPECT_NE(opened.error.find("1..15"), std::string::npos) << opened.error;
}

TEST(SocketCanOpen, FactoryPassesTheReasonOn) {
  MonotonicClock clock;
  const CanPortOpenResult opened = open_can_port("socketcan:vcan0", clock);
  if (kernel_lacks_can()) {
    EXPECT_FALSE(opened.port);
    EXPECT_NE(opened.error.find("'socketcan:vcan0'"), std::string::npos) << opened.error;
    EXPECT_NE(opened.error.find("no CAN support"), std::string::npos) << opened.error;
  } else {
    EXPECT_TRUE(opened.port || !opened.error.empty());
  }
}

}  // namespace
}  // namespace exc::hal
