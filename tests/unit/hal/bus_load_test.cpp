// Bus-load budget at 1 Mbit/s and 1 kHz of the CANopen network (docs/protocol.md, "Bus load"):
// derived from the encoded frames of the default mapping, then measured from every frame the
// controller and the six devices put on the bus, during the boot and in one second of Operational.
// The figures asserted here are the ones printed in the document:
//   build/debug/tests/unit/hal/hal_unit_tests --gtest_filter='BusLoad.*'
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "exc/hal/codec.hpp"
#include "exc/hal/controller_bus.hpp"
#include "exc/hal/memory_bus.hpp"
#include "exc/hal/plant_bus.hpp"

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
  EXPECT_EQ(worst_case_frame_bits(4), 95U);
  EXPECT_EQ(worst_case_frame_bits(5), 105U);
  EXPECT_EQ(worst_case_frame_bits(6), 115U);
  EXPECT_EQ(worst_case_frame_bits(8), 135U);
}

TEST(BusLoad, BudgetOfTheStandardFramesAtOneKilohertz) {
  // Cyclic frames of every control period, encoded by the codecs (their DLCs are the truth).
  std::uint32_t cyclic_bits = worst_case_frame_bits(encode(SyncMessage{1}).value.dlc);
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const auto joint = static_cast<Joint>(j);
    cyclic_bits += worst_case_frame_bits(encode(EncoderPosition{joint, 0}).value.dlc);
    cyclic_bits +=
        worst_case_frame_bits(encode(ValveDemand{joint, 0.0, ValveMode::Hold}).value.dlc);
  }
  // Periodic but slower: each valve's status every 10th SYNC, 7 heartbeats every 100 ms.
  const double status_bits = 3.0 * worst_case_frame_bits(encode(ValveStatus{}).value.dlc) / 10.0;
  const double heartbeat_bits = 7.0 * worst_case_frame_bits(encode(Heartbeat{}).value.dlc) / 100.0;
  const double average_bits = cyclic_bits + status_bits + heartbeat_bits;
  // SDO in Operational: one request per period from the controller (sdo_frames_per_cycle = 1)
  // and the device's response.
  const std::uint32_t sdo_bits = 2U * worst_case_frame_bits(kSdoDlc);
  // Blocking: a lower-priority frame already on the wire delays the cyclic set by at most the
  // longest frame (an SDO or EMCY frame, 8 bytes).
  const std::uint32_t blocking_bits = worst_case_frame_bits(kSdoDlc);

  std::printf(
      "cyclic %u bit/period (%.1f %%), status %.1f, heartbeats %.2f, average %.2f bit "
      "(%.2f %%), with SDO %.2f bit (%.2f %%), cyclic + blocking %u bit\n",
      cyclic_bits, 100.0 * cyclic_bits / kBitsPerPeriod, status_bits, heartbeat_bits, average_bits,
      100.0 * average_bits / kBitsPerPeriod, average_bits + sdo_bits,
      100.0 * (average_bits + sdo_bits) / kBitsPerPeriod, cyclic_bits + blocking_bits);

  // The figures of docs/protocol.md.
  EXPECT_EQ(cyclic_bits, 635U);  // 65 + 3·95 + 3·95
  EXPECT_DOUBLE_EQ(status_bits, 28.5);
  EXPECT_DOUBLE_EQ(heartbeat_bits, 4.55);
  EXPECT_NEAR(average_bits, 668.05, 1e-9);
  EXPECT_NEAR(average_bits + sdo_bits, 938.05, 1e-9);
  EXPECT_LT(average_bits + sdo_bits, kBitsPerPeriod);
  EXPECT_EQ(cyclic_bits + blocking_bits, 770U);
  // Best case (no stuff bits: 44 + 8n + 3) of the cyclic set.
  auto unstuffed = [](std::uint8_t dlc) { return 44U + 8U * dlc + 3U; };
  EXPECT_EQ(
      unstuffed(kSyncDlc) + 3U * unstuffed(kEncoderPositionDlc) + 3U * unstuffed(kValveDemandDlc),
      529U);
}

/// What a frame is on this network, by identifier.
std::string kind_of(const CanFrame& f) {
  const std::uint32_t function = f.id & 0x780U;
  if (f.id == kSyncId) {
    return "SYNC";
  }
  if (f.id == kNmtId) {
    return "NMT";
  }
  if (function == kTpdo1BaseId && f.id >= 0x191 && f.id <= 0x193) {
    return "encoder TPDO1 (6004h)";
  }
  if (function == kTpdo1BaseId && f.id >= 0x1A1 && f.id <= 0x1A3) {
    return "valve TPDO1 (6041h, 2103h)";
  }
  if (function == kRpdo1BaseId && f.id >= 0x221 && f.id <= 0x223) {
    return "valve RPDO1 (6040h, 2100h)";
  }
  if (function == kHeartbeatBaseId) {
    return "heartbeat";
  }
  if (function == kSdoRequestBaseId) {
    return "SDO request";
  }
  if (function == kSdoResponseBaseId) {
    return "SDO response";
  }
  if (function == kEmergencyBaseId) {
    return "EMCY";
  }
  return "other";
}

TEST(BusLoad, MeasuredFromTheBootAndOneSecondOfOperational) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& controller_side = bus.add_endpoint(clock);
  auto& plant_side = bus.add_endpoint(clock);
  struct Kind {
    int frames = 0;
    int bits = 0;
  };
  std::map<std::string, Kind> kinds;
  int cycle_sdo_requests = 0;
  int cycle_sdo_responses = 0;
  bool record = false;
  bus.set_hook([&](CanFrame& frame, std::size_t, std::size_t) {
    const std::string kind = kind_of(frame);
    cycle_sdo_requests += kind == "SDO request" ? 1 : 0;
    cycle_sdo_responses += kind == "SDO response" ? 1 : 0;
    if (record) {
      Kind& k = kinds[kind];
      ++k.frames;
      k.bits += static_cast<int>(worst_case_frame_bits(frame.dlc));
    }
    return FrameFate{};
  });
  ControllerBus controller(controller_side, clock);
  PlantBus plant(plant_side, clock);
  const auto cycle = [&](bool operational) {
    if (operational) {
      (void)controller.send_sync();
    }
    (void)plant.poll(clock.now_ns());
    (void)controller.poll(clock.now_ns());
    if (operational) {
      (void)controller.send_hold();
    }
    (void)controller.service();
    (void)plant.poll(clock.now_ns());
    clock.advance(1'000'000);
  };

  // The boot, in the executive's order: the devices Pre-operational, no SYNC yet.
  controller.start_boot();
  int boot_cycles = 0;
  int sdo_frames = 0;
  int most_requests = 0;
  int most_responses = 0;
  while (!controller.boot_status().complete && boot_cycles < 5000) {
    cycle_sdo_requests = 0;
    cycle_sdo_responses = 0;
    cycle(false);
    ++boot_cycles;
    sdo_frames += cycle_sdo_requests + cycle_sdo_responses;
    most_requests = std::max(most_requests, cycle_sdo_requests);
    most_responses = std::max(most_responses, cycle_sdo_responses);
  }
  ASSERT_TRUE(controller.boot_status().complete);
  std::printf(
      "boot: %d cycles, %d SDO frames (%d transfers), at most %d requests and %d "
      "responses in a cycle\n",
      boot_cycles, sdo_frames, sdo_frames / 2, most_requests, most_responses);
  // Bounded per cycle by sdo_frames_per_cycle_boot (3), whatever six devices ask for.
  EXPECT_EQ(most_requests, 3);
  EXPECT_LE(most_responses, 3);

  (void)controller.send_nmt(NmtCommand::Start);
  for (int i = 0; i < 1000; ++i) {
    cycle(true);  // settle: first heartbeats, the status TPDOs' SYNC start
  }
  record = true;
  for (int i = 0; i < 1000; ++i) {
    cycle(true);  // one second
  }
  int total = 0;
  int cyclic = 0;
  for (const auto& [name, k] : kinds) {
    std::printf("%-28s %5d frames/s  %6.2f bits/period\n", name.c_str(), k.frames, k.bits / 1000.0);
    total += k.bits;
    if (name == "SYNC" || name.rfind("encoder", 0) == 0 || name.rfind("valve RPDO1", 0) == 0) {
      cyclic += k.bits;
    }
  }
  std::printf("cyclic set %.2f bits/period, average %.2f bits/period (%.2f %% of 1 Mbit/s)\n",
              cyclic / 1000.0, total / 1000.0, total / 10000.0);
  EXPECT_EQ(kinds["other"].frames, 0);
  EXPECT_EQ(kinds["EMCY"].frames, 0);
  EXPECT_EQ(kinds["SDO request"].frames, 0);
  EXPECT_EQ(kinds["SYNC"].frames, 1000);
  EXPECT_EQ(kinds["encoder TPDO1 (6004h)"].frames, 3000);
  EXPECT_EQ(kinds["valve RPDO1 (6040h, 2100h)"].frames, 3000);
  EXPECT_EQ(kinds["valve TPDO1 (6041h, 2103h)"].frames, 300);
  EXPECT_EQ(kinds["heartbeat"].frames, 70);
  EXPECT_EQ(cyclic, 635'000);  // 65 + 3·95 + 3·95 per period
  EXPECT_EQ(total, 668'050);   // + 0.3·3·95 valve status + 0.07·65 heartbeats
}

// Issue 16, phase 2 (docs/hydraulics.md, "The bus budget of the hydraulic process data"): the
// valves take spool setpoints (6300h) and report their A/B chamber pressures, one CiA 404
// transducer reports the supply pressure; the force loop needs the pressures every cycle. Three
// plans for the process data, each frame at its worst-case length; the document's table is this
// test's output. Every value is an INTEGER16 (2 bytes), the control word UNSIGNED16, the encoder
// position 4 bytes as today. A plan is planned here, not yet run.
struct PlanFrame {
  const char* what;
  std::uint8_t dlc;
  double per_period;  // frames per 1 ms period (all nodes together)
};

struct PlanBudget {
  double average_bits = 0.0;      // every frame, heartbeats included
  std::uint32_t cyclic_bits = 0;  // the frames of every period
};

PlanBudget budget(const std::vector<PlanFrame>& frames, std::size_t heartbeat_nodes,
                  const char* name) {
  PlanBudget b;
  std::printf("%s\n", name);
  for (const PlanFrame& f : frames) {
    const double bits = f.per_period * worst_case_frame_bits(f.dlc);
    b.average_bits += bits;
    if (f.per_period >= 1.0) {
      b.cyclic_bits += static_cast<std::uint32_t>(bits);
    }
    std::printf("  %-62s dlc %u  %5.2f/period  %7.2f bit\n", f.what, f.dlc, f.per_period, bits);
  }
  const double heartbeats = static_cast<double>(heartbeat_nodes) * worst_case_frame_bits(1) / 100.0;
  b.average_bits += heartbeats;
  std::printf("  %-62s        %5.2f/period  %7.2f bit\n", "heartbeats (100 ms)",
              static_cast<double>(heartbeat_nodes) / 100.0, heartbeats);
  std::printf("  cyclic %u bit (%.1f %%), average %.2f bit (%.2f %%)\n", b.cyclic_bits,
              100.0 * b.cyclic_bits / kBitsPerPeriod, b.average_bits,
              100.0 * b.average_bits / kBitsPerPeriod);
  return b;
}

TEST(BusLoad, HydraulicProcessDataPlansAtOneKilohertz) {
  // A: the torque plant's shape with spool and pressures: one demand and one status PDO per valve
  // every period.
  const PlanBudget a = budget({{"SYNC (counter)", 1, 1.0},
                               {"encoder TPDO1 (6004h) x3", 4, 3.0},
                               {"valve TPDO2 (6301h spool, pA, pB) x3", 6, 3.0},
                               {"supply transducer TPDO1 (CiA 404, p_supply)", 2, 1.0},
                               {"valve RPDO2 (6040h, 6300h) x3", 4, 3.0}},
                              8, "A: per-valve PDOs, everything every period");
  // B: the control word leaves the cyclic demand (event-driven on change, and every 100 ms); the
  // spool's actual value goes to a 100 ms status PDO.
  const PlanBudget b = budget({{"SYNC (counter)", 1, 1.0},
                               {"encoder TPDO1 (6004h) x3", 4, 3.0},
                               {"valve TPDO2 (pA, pB) x3", 4, 3.0},
                               {"supply transducer TPDO1 (p_supply)", 2, 1.0},
                               {"valve RPDO2 (6300h) x3", 2, 3.0},
                               {"valve TPDO1 (6041h, 6301h) x3, every 10th SYNC", 4, 0.3},
                               {"valve RPDO1 (6040h) x3, every 100 ms", 2, 0.03}},
                              8, "B: control word and spool actual out of the cyclic set");
  // C: as B, but one controller TPDO carries the three spool setpoints and every valve's RPDO
  // receives it, mapping the other two valves' slots to dummy entries (CiA 301 dummy mapping,
  // 0003h INTEGER16); one more for the three control words.
  const PlanBudget c = budget({{"SYNC (counter)", 1, 1.0},
                               {"encoder TPDO1 (6004h) x3", 4, 3.0},
                               {"valve TPDO2 (pA, pB) x3", 4, 3.0},
                               {"supply transducer TPDO1 (p_supply)", 2, 1.0},
                               {"controller TPDO (three 6300h setpoints), one frame", 6, 1.0},
                               {"valve TPDO1 (6041h, 6301h) x3, every 10th SYNC", 4, 0.3},
                               {"controller TPDO (three 6040h), every 100 ms", 6, 0.01}},
                              8, "C: one frame for the three spool setpoints");
  EXPECT_EQ(a.cyclic_bits, 65U + 285U + 345U + 75U + 285U);  // 1055: over the period
  EXPECT_EQ(b.cyclic_bits, 65U + 285U + 285U + 75U + 225U);  // 935
  EXPECT_EQ(c.cyclic_bits, 65U + 285U + 285U + 75U + 115U);  // 825
  EXPECT_GT(a.cyclic_bits, kBitsPerPeriod);
  EXPECT_NEAR(b.average_bits, 935.0 + 28.5 + 2.25 + 5.2, 1e-9);
  EXPECT_NEAR(c.average_bits, 825.0 + 28.5 + 1.15 + 5.2, 1e-9);
  // What is left for SDO in Operational: one request and its response are 270 bits, which
  // neither B nor C has every period; C leaves room for one every 2nd period.
  const double sdo_pair = 2.0 * worst_case_frame_bits(kSdoDlc);
  EXPECT_GT(b.average_bits + sdo_pair, kBitsPerPeriod);
  EXPECT_GT(c.average_bits + sdo_pair, kBitsPerPeriod);
  EXPECT_LT(c.average_bits + sdo_pair / 2.0, kBitsPerPeriod);
  EXPECT_GT(b.average_bits + sdo_pair / 2.0, kBitsPerPeriod);
  // The controller waits for the encoders only (their COB-IDs 191h..193h win arbitration over
  // the valves' 28xh pressure TPDOs, which then go while it computes; the pressures it uses are
  // the ones of the period's SYNC, or the last ones when they come late). Its demand must
  // outrank them too: 180h + 1 for the controller's TPDO. Worst case from the SYNC to the end
  // of the demand: a lower-priority frame already on the wire (135), SYNC, the three encoder
  // frames, the controller's computation, one pressure frame already started when the demand
  // is ready (95), the demand (115). Left for the computation:
  const std::uint32_t fixed = 135U + 65U + 285U + 95U + 115U;
  std::printf("C: SYNC to demand without the computation %u bit: %u us left for it at 1 Mbit/s\n",
              fixed, 1000U - fixed);
  EXPECT_EQ(1000U - fixed, 305U);
}

}  // namespace
}  // namespace exc::hal
