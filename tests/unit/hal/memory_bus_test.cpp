// MemoryBus: broadcast delivery, timestamps, filters, overflow, test hooks.
#include <gtest/gtest.h>

#include "exc/hal/memory_bus.hpp"

namespace exc::hal {
namespace {

CanFrame frame_with(std::uint32_t id, std::uint8_t first_byte = 0) {
  CanFrame frame;
  frame.id = id;
  frame.dlc = 1;
  frame.data[0] = first_byte;
  return frame;
}

TEST(MemoryBus, DeliversToEveryOtherEndpointWithSenderTimestamp) {
  SimulatedClock clock_a(1000);
  SimulatedClock clock_b(5000);
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock_a);
  auto& b = bus.add_endpoint(clock_b);
  auto& c = bus.add_endpoint(clock_b);
  ASSERT_EQ(a.send(frame_with(0x123, 7)), SendStatus::Ok);
  CanFrame out;
  EXPECT_EQ(a.receive(out, 0), ReceiveStatus::Timeout);  // not to the sender
  ASSERT_EQ(b.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.id, 0x123U);
  EXPECT_EQ(out.data[0], 7);
  EXPECT_EQ(out.timestamp_ns, 1000);
  ASSERT_EQ(c.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(b.receive(out, 0), ReceiveStatus::Timeout);
  EXPECT_EQ(a.counters().frames_sent, 1U);
  EXPECT_EQ(b.counters().frames_received, 1U);
  EXPECT_EQ(bus.frames_on_bus(), 1U);
}

TEST(MemoryBus, KeepsOrder) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock);
  for (std::uint8_t i = 0; i < 10; ++i) {
    ASSERT_EQ(a.send(frame_with(0x100, i)), SendStatus::Ok);
  }
  for (std::uint8_t i = 0; i < 10; ++i) {
    CanFrame out;
    ASSERT_EQ(b.receive(out, 0), ReceiveStatus::Frame);
    EXPECT_EQ(out.data[0], i);
  }
}

TEST(MemoryBus, OverflowIsCountedAndOldFramesKept) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock, 4);
  for (std::uint8_t i = 0; i < 6; ++i) {
    ASSERT_EQ(a.send(frame_with(0x100, i)), SendStatus::Ok);
  }
  EXPECT_EQ(b.queued(), 4U);
  EXPECT_EQ(b.counters().receive_overruns, 2U);
  EXPECT_EQ(bus.overflows(), 2U);
  CanFrame out;
  ASSERT_EQ(b.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.data[0], 0);
  // Ring buffer wraps correctly.
  for (std::uint8_t i = 6; i < 9; ++i) {
    (void)a.send(frame_with(0x100, i));
  }
  std::vector<int> got;
  while (b.receive(out, 0) == ReceiveStatus::Frame) {
    got.push_back(out.data[0]);
  }
  EXPECT_EQ(got, (std::vector<int>{1, 2, 3, 6}));
}

TEST(MemoryBus, RejectsInvalidFramesAndHonoursBusState) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock);
  CanFrame frame = frame_with(0x800);
  EXPECT_EQ(a.send(frame), SendStatus::Invalid);
  frame = frame_with(0x100);
  frame.dlc = 9;
  EXPECT_EQ(a.send(frame), SendStatus::Invalid);
  frame = frame_with(0x1ABCDEF);
  frame.flags = CanFrame::kFlagExtended;
  EXPECT_EQ(a.send(frame), SendStatus::Ok);
  a.set_bus_state(BusState::BusOff);
  EXPECT_EQ(a.send(frame_with(0x100)), SendStatus::BusOff);
  a.set_bus_state(BusState::Down);
  EXPECT_EQ(a.send(frame_with(0x100)), SendStatus::Down);
  EXPECT_EQ(a.counters().send_errors, 2U);
  b.set_bus_state(BusState::Down);
  CanFrame out;
  EXPECT_EQ(b.receive(out, 0), ReceiveStatus::Down);
}

TEST(MemoryBus, FiltersSelectFrames) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock);
  const std::array<CanFilter, 1> filters{CanFilter{0x180, 0x780, false}};
  ASSERT_TRUE(b.set_filters(filters));
  (void)a.send(frame_with(0x191));
  (void)a.send(frame_with(0x221));
  (void)a.send(frame_with(0x193));
  CanFrame out;
  ASSERT_EQ(b.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.id, 0x191U);
  ASSERT_EQ(b.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.id, 0x193U);
  EXPECT_EQ(b.receive(out, 0), ReceiveStatus::Timeout);
}

TEST(MemoryBus, HookDropsCorruptsAndDelays) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock);
  auto& c = bus.add_endpoint(clock);
  bus.set_hook([](CanFrame& frame, std::size_t sender, std::size_t receiver) {
    FrameFate fate;
    EXPECT_EQ(sender, 0U);
    if (frame.data[0] == 1 && receiver == 1) {
      fate.drop = true;  // drop towards b only
    }
    if (frame.data[0] == 2) {
      frame.data[0] = 0xEE;  // corrupt
    }
    if (frame.data[0] == 3 && receiver == 2) {
      fate.delay_ns = 500;
    }
    return fate;
  });
  (void)a.send(frame_with(0x100, 1));
  (void)a.send(frame_with(0x100, 2));
  CanFrame out;
  ASSERT_EQ(b.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.data[0], 0xEE);
  EXPECT_EQ(b.receive(out, 0), ReceiveStatus::Timeout);
  ASSERT_EQ(c.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.data[0], 1);
  ASSERT_EQ(c.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.data[0], 0xEE);
  EXPECT_EQ(bus.hook_drops(), 1U);

  (void)a.send(frame_with(0x100, 3));
  ASSERT_EQ(b.receive(out, 0), ReceiveStatus::Frame);  // not delayed towards b
  EXPECT_EQ(c.receive(out, 0), ReceiveStatus::Timeout);
  clock.advance(499);
  EXPECT_EQ(c.receive(out, 0), ReceiveStatus::Timeout);
  clock.advance(1);
  ASSERT_EQ(c.receive(out, 0), ReceiveStatus::Frame);
  EXPECT_EQ(out.data[0], 3);
  EXPECT_EQ(out.timestamp_ns, 0);  // stamped when sent
}

}  // namespace
}  // namespace exc::hal
