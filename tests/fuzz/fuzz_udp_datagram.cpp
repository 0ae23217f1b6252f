// libFuzzer target: the UDP tunnel's datagram parser (cannelloni version 2), socket-free.
//
// The input is one datagram. Invariants: a datagram is accepted only when it is exactly the size
// its frames announce (header + per frame 5 bytes + data bytes unless RTR); every decoded frame
// is a valid classic CAN frame (dlc <= 8, standard ids within 11 bits, extended within 29 bits,
// error frames never flagged remote); a rejected datagram decodes no frames; the result does not
// depend on the size of the output buffer beyond truncation.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "exc/hal/udp_tunnel_port.hpp"
#include "fuzz_check.hpp"

using exc::hal::CanFrame;
using exc::hal::DatagramReject;
using exc::hal::ParsedDatagram;
using exc::hal::UdpTunnelPort;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static std::array<CanFrame, UdpTunnelPort::kMaxFramesPerDatagram> frames{};
  static std::array<CanFrame, 2> few{};
  const std::span<const std::uint8_t> datagram(data, size);
  const ParsedDatagram parsed = exc::hal::parse_datagram(datagram, frames);
  const ParsedDatagram truncated = exc::hal::parse_datagram(datagram, few);
  EXC_FUZZ_CHECK(parsed.reject == truncated.reject);
  if (parsed.reject != DatagramReject::None) {
    EXC_FUZZ_CHECK(parsed.frame_count == 0);
    return 0;
  }
  EXC_FUZZ_CHECK(size >= UdpTunnelPort::kHeaderBytes && size <= UdpTunnelPort::kMaxDatagramBytes);
  const std::size_t announced = (static_cast<std::size_t>(data[3]) << 8U) | data[4];
  EXC_FUZZ_CHECK(parsed.frame_count == announced);
  EXC_FUZZ_CHECK(truncated.frame_count == (announced < few.size() ? announced : few.size()));
  EXC_FUZZ_CHECK(parsed.sequence == data[2]);
  std::size_t expected_size = UdpTunnelPort::kHeaderBytes;
  for (std::size_t i = 0; i < parsed.frame_count; ++i) {
    const CanFrame& frame = frames[i];
    EXC_FUZZ_CHECK(frame.dlc <= CanFrame::kMaxDlc);
    EXC_FUZZ_CHECK(!(frame.error() && frame.remote()));
    EXC_FUZZ_CHECK(!(frame.error() && frame.extended()));
    if (frame.extended() || frame.error()) {
      EXC_FUZZ_CHECK(frame.id <= CanFrame::kExtendedIdMask);
    } else {
      EXC_FUZZ_CHECK(frame.id <= CanFrame::kStandardIdMask);
    }
    expected_size += UdpTunnelPort::kFrameHeaderBytes + (frame.remote() ? 0U : frame.dlc);
    if (i < few.size()) {
      EXC_FUZZ_CHECK(few[i].id == frame.id && few[i].dlc == frame.dlc &&
                     few[i].flags == frame.flags && few[i].data == frame.data);
    }
  }
  EXC_FUZZ_CHECK(expected_size == size);
  return 0;
}
