// NMT while valves are Active (PlantBus, the valve drivers' side). Any NMT frame is acted on in
// any state, from any sender (NMT has no source on the bus); every transition out of Operational
// must therefore land in Hold with no torque applied, and commands for other nodes must change
// nothing.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>

#include "exc/hal/protocol.hpp"
#include "rig.hpp"

namespace exc::hal::reliability {
namespace {

constexpr std::array<double, kJointCount> kTorque_Nm{2.0e5, -1.0e5, 4.0e4};

CanFrame nmt_frame(NmtCommand command, std::uint8_t node) {
  return encode(NmtMessage{command, node}).value;
}

void expect_all_active(const PlantBus& plant) {
  for (std::size_t i = 0; i < kJointCount; ++i) {
    const ValveCommand& valve = plant.valve(static_cast<Joint>(i));
    EXPECT_EQ(valve.mode, ValveMode::Active) << i;
    EXPECT_EQ(valve.effective_torque_Nm(), kTorque_Nm[i]) << i;
  }
}

struct NmtCase {
  NmtCommand command;
  NmtState state_after;
};

class NmtWhileActive : public ::testing::TestWithParam<NmtCase> {};

TEST_P(NmtWhileActive, EveryValveHoldsAtOnceWhenAddressedToAll) {
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle(kTorque_Nm, ValveMode::Active));
  expect_all_active(rig.plant);
  rig.inject(nmt_frame(GetParam().command, kAllNodes));  // from anyone: NMT has no source
  (void)rig.plant.poll(rig.clock.now_ns());
  for (std::size_t i = 0; i < kJointCount; ++i) {
    const auto joint = static_cast<Joint>(i);
    EXPECT_EQ(rig.plant.valve_state(joint), GetParam().state_after) << i;
    EXPECT_EQ(rig.plant.valve(joint).mode, ValveMode::Hold) << i;
    EXPECT_EQ(rig.plant.valve(joint).effective_torque_Nm(), 0.0) << i;
  }
  // The controller's next demands are refused while not Operational: the valves keep holding.
  // The encoders left Operational too, so they send no positions: the cycle cannot complete.
  EXPECT_FALSE(rig.cycle(kTorque_Nm, ValveMode::Active));
  for (std::size_t i = 0; i < kJointCount; ++i) {
    EXPECT_EQ(rig.plant.valve(static_cast<Joint>(i)).mode, ValveMode::Hold) << i;
  }
  EXPECT_GE(rig.plant.rejects()[RejectReason::NotOperational], kJointCount);
}

TEST_P(NmtWhileActive, OnlyTheAddressedValveHolds) {
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle(kTorque_Nm, ValveMode::Active));
  rig.inject(nmt_frame(GetParam().command, valve_node(Joint::Stick)));
  (void)rig.plant.poll(rig.clock.now_ns());
  EXPECT_EQ(rig.plant.valve(Joint::Stick).mode, ValveMode::Hold);
  EXPECT_EQ(rig.plant.valve(Joint::Stick).effective_torque_Nm(), 0.0);
  EXPECT_EQ(rig.plant.valve(Joint::Boom).mode, ValveMode::Active);
  EXPECT_EQ(rig.plant.valve(Joint::Bucket).mode, ValveMode::Active);
}

INSTANTIATE_TEST_SUITE_P(
    Commands, NmtWhileActive,
    ::testing::Values(NmtCase{NmtCommand::Stop, NmtState::Stopped},
                      NmtCase{NmtCommand::EnterPreOperational, NmtState::PreOperational},
                      NmtCase{NmtCommand::ResetNode, NmtState::PreOperational},
                      NmtCase{NmtCommand::ResetCommunication, NmtState::PreOperational}));

TEST(NmtWhileActiveOthers, CommandsForOtherNodesChangeNothing) {
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle(kTorque_Nm, ValveMode::Active));
  for (const std::uint8_t node : {kControllerNode, std::uint8_t{0x30}, std::uint8_t{0x7F}}) {
    for (const NmtCommand command : {NmtCommand::Stop, NmtCommand::ResetNode}) {
      rig.inject(nmt_frame(command, node));
    }
  }
  (void)rig.plant.poll(rig.clock.now_ns());
  expect_all_active(rig.plant);
  for (std::size_t i = 0; i < kJointCount; ++i) {
    EXPECT_EQ(rig.plant.valve_state(static_cast<Joint>(i)), NmtState::Operational) << i;
  }
}

TEST(NmtWhileActiveOthers, StartWhileOperationalChangesNothing) {
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle(kTorque_Nm, ValveMode::Active));
  rig.inject(nmt_frame(NmtCommand::Start, kAllNodes));
  (void)rig.plant.poll(rig.clock.now_ns());
  expect_all_active(rig.plant);
}

// Found by fuzz_bus (EXC_FUZZ_FRESH_DEMAND_AFTER_START): after Stop (or Pre-operational) and a
// later Start, PlantBus used to re-apply the last demand it accepted before the Stop, Active with
// its old torque, until the command timeout. A valve entering Operational now holds until a fresh
// demand arrives (PlantBus::apply_nmt).
TEST(NmtRestart, StartAfterStopHoldsUntilAFreshDemand) {
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle(kTorque_Nm, ValveMode::Active));
  rig.inject(nmt_frame(NmtCommand::Stop, kAllNodes));
  (void)rig.plant.poll(rig.clock.now_ns());
  rig.clock.advance(1'000'000);
  rig.inject(nmt_frame(NmtCommand::Start, kAllNodes));
  (void)rig.plant.poll(rig.clock.now_ns());
  for (std::size_t i = 0; i < kJointCount; ++i) {
    EXPECT_EQ(rig.plant.valve(static_cast<Joint>(i)).mode, ValveMode::Hold) << i;
    EXPECT_EQ(rig.plant.valve(static_cast<Joint>(i)).effective_torque_Nm(), 0.0) << i;
  }
}

}  // namespace
}  // namespace exc::hal::reliability
