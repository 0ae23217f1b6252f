// Bus-load budget at 1 Mbit/s and 1 kHz from the actual encoded frames (docs/protocol.md, "Bus
// load"). The figures asserted here are the ones printed in the document.
#include <gtest/gtest.h>

#include <cstdio>

#include "exc/hal/codec.hpp"

namespace exc::hal {
namespace {

constexpr double kBitRate_bit_s = 1.0e6;
constexpr double kPeriod_s = 1.0e-3;
constexpr double kBitsPerPeriod = kBitRate_bit_s * kPeriod_s;  // 1000

TEST(BusLoad, WorstCaseFrameLength) {
  // 44 + 8n + floor((34 + 8n - 1)/4) + 3.
  EXPECT_EQ(worst_case_frame_bits(0), 55U);
  EXPECT_EQ(worst_case_frame_bits(1), 65U);
  EXPECT_EQ(worst_case_frame_bits(2), 75U);
  EXPECT_EQ(worst_case_frame_bits(3), 85U);
  EXPECT_EQ(worst_case_frame_bits(5), 105U);
  EXPECT_EQ(worst_case_frame_bits(6), 115U);
  EXPECT_EQ(worst_case_frame_bits(8), 135U);
}

TEST(BusLoad, BudgetAtOneKilohertz) {
  // Cyclic frames of every control period, encoded by the codecs (their DLCs are the truth).
  std::uint32_t cyclic_bits = worst_case_frame_bits(encode(SyncMessage{1}).value.dlc);
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const auto joint = static_cast<Joint>(j);
    cyclic_bits += worst_case_frame_bits(encode(EncoderPosition{joint, 0, 1, 1}).value.dlc);
    cyclic_bits +=
        worst_case_frame_bits(encode(ValveDemand{joint, 0.0, ValveMode::Hold, 1}).value.dlc);
  }
  // Periodic but slower: valve status every 10 SYNCs, 7 heartbeats every 100 ms.
  const double status_bits = 3.0 * worst_case_frame_bits(encode(ValveStatus{}).value.dlc) / 10.0;
  const double heartbeat_bits = 7.0 * worst_case_frame_bits(encode(Heartbeat{}).value.dlc) / 100.0;
  const double average_bits = cyclic_bits + status_bits + heartbeat_bits;
  // Blocking: a lower-priority frame already on the wire delays the cyclic set by at most the
  // longest frame (EMCY, 8 bytes).
  const std::uint32_t blocking_bits = worst_case_frame_bits(encode(Emergency{}).value.dlc);

  std::printf(
      "cyclic %u bit/period (%.1f %%), status %.1f, heartbeats %.2f, average %.2f bit "
      "(%.2f %%), headroom %.2f %%, cyclic + blocking %u bit\n",
      cyclic_bits, 100.0 * cyclic_bits / kBitsPerPeriod, status_bits, heartbeat_bits, average_bits,
      100.0 * average_bits / kBitsPerPeriod, 100.0 * (1.0 - average_bits / kBitsPerPeriod),
      cyclic_bits + blocking_bits);

  // The figures of docs/protocol.md.
  EXPECT_EQ(cyclic_bits, 725U);  // 65 + 3·115 + 3·105
  EXPECT_DOUBLE_EQ(status_bits, 25.5);
  EXPECT_DOUBLE_EQ(heartbeat_bits, 4.55);
  EXPECT_NEAR(100.0 * average_bits / kBitsPerPeriod, 75.505, 1e-9);
  EXPECT_EQ(cyclic_bits + blocking_bits, 860U);
  EXPECT_LT(cyclic_bits + blocking_bits, static_cast<std::uint32_t>(kBitsPerPeriod));

  // Best case (no stuff bits: 44 + 8n + 3) of the cyclic set, and the rejected alternative of a
  // valve status PDO every period.
  auto unstuffed = [](std::uint8_t dlc) { return 44U + 8U * dlc + 3U; };
  const std::uint32_t best_bits =
      unstuffed(kSyncDlc) + 3U * unstuffed(kEncoderPositionDlc) + 3U * unstuffed(kValveDemandDlc);
  EXPECT_EQ(best_bits, 601U);
  const double status_every_period_bits =
      cyclic_bits + 3.0 * worst_case_frame_bits(kValveStatusDlc) + heartbeat_bits;
  EXPECT_NEAR(100.0 * status_every_period_bits / kBitsPerPeriod, 98.455, 1e-9);
}

}  // namespace
}  // namespace exc::hal
