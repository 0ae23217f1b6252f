// Trust boundary on the bus: frames from node ids that must not talk to a receiver are ignored
// (no state changes) and counted under unknown_id / unexpected_id. docs/safety.md "Trust
// boundary" states what this does and does not protect against.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

#include "exc/hal/protocol.hpp"
#include "rig.hpp"

namespace exc::hal::reliability {
namespace {

/// Well-formed payloads for every function code a remote node may use, from node `node`.
std::vector<CanFrame> remote_node_frames(std::uint8_t node, std::uint8_t sync_counter) {
  const std::array<std::uint8_t, 8> emcy{0x00, 0x50, 0x01, 0, 0, 0, 0, 0};  // 0x5000 hardware
  const std::array<std::uint8_t, 6> position{0x10,        0x00, 0x00, 0x00, kEncoderStatusValid,
                                             sync_counter};
  const std::array<std::uint8_t, 3> status{0x0A, 0x00, sync_counter};  // Active + fault
  const std::array<std::uint8_t, 1> heartbeat{static_cast<std::uint8_t>(NmtState::Operational)};
  return {make_frame(kEmergencyBaseId + node, emcy), make_frame(kTpdo1BaseId + node, position),
          make_frame(kTpdo2BaseId + node, status), make_frame(kHeartbeatBaseId + node, heartbeat)};
}

std::vector<std::uint8_t> unknown_nodes() {
  std::vector<std::uint8_t> nodes;
  for (std::uint8_t node = 2; node <= 0x7F; ++node) {
    if (!is_known_node(node)) {
      nodes.push_back(node);
    }
  }
  return nodes;
}

/// Poll until the controller's queue is empty; returns the frames read.
std::uint32_t drain(ControllerBus& controller, std::int64_t now_ns) {
  std::uint32_t frames = 0;
  for (int round = 0; round < 100; ++round) {
    const PollResult result = controller.poll(now_ns);
    frames += result.frames;
    if (result.frames == 0) {
      break;
    }
  }
  return frames;
}

std::uint32_t drain(PlantBus& plant, std::int64_t now_ns) {
  std::uint32_t frames = 0;
  for (int round = 0; round < 100; ++round) {
    const PlantPollResult result = plant.poll(now_ns);
    frames += result.frames;
    if (result.frames == 0) {
      break;
    }
  }
  return frames;
}

void expect_controller_untouched(const ControllerBus& controller) {
  for (const NodeStatus& node : controller.node_status()) {
    EXPECT_FALSE(node.heard) << "node " << int{node.node};
    EXPECT_FALSE(node.in_error) << "node " << int{node.node};
    EXPECT_EQ(node.emergency_count, 0U) << "node " << int{node.node};
  }
  for (std::size_t i = 0; i < kJointCount; ++i) {
    EXPECT_FALSE(controller.encoder(static_cast<Joint>(i)).fresh) << i;
    EXPECT_FALSE(controller.valve_status_received(static_cast<Joint>(i))) << i;
  }
  EXPECT_EQ(controller.frames_accepted(), 0U);
}

TEST(ControllerBusTrust, FramesFromUnknownNodesAreIgnoredAndCounted) {
  IntruderRig rig;
  (void)rig.controller.send_sync();  // counter 1; the plant never polls, so nothing answers
  std::uint64_t sent = 0;
  for (const std::uint8_t node : unknown_nodes()) {
    for (const CanFrame& frame : remote_node_frames(node, rig.controller.sync_counter())) {
      rig.inject(frame);
      ++sent;
    }
  }
  ASSERT_EQ(sent, 4U * (0x7F - 1 - 6));  // node ids 2..127 less the six remote nodes
  EXPECT_EQ(drain(rig.controller, rig.clock.now_ns()), sent);
  EXPECT_EQ(rig.controller.rejects()[RejectReason::UnknownId], sent);
  EXPECT_EQ(rig.controller.rejects().total(), sent);
  expect_controller_untouched(rig.controller);
  EXPECT_EQ(rig.controller.sync_counter(), 1U);
}

TEST(ControllerBusTrust, KnownNodesInTheWrongRoleAreIgnoredAndCounted) {
  IntruderRig rig;
  (void)rig.controller.send_sync();
  const std::uint8_t counter = rig.controller.sync_counter();
  const std::array<std::uint8_t, 6> position{0x10, 0, 0, 0, kEncoderStatusValid, counter};
  const std::array<std::uint8_t, 3> status{0x02, 0x00, counter};
  std::vector<CanFrame> unknown;  // ids no node of this network uses: unknown_id
  for (const std::uint8_t valve : kValveNodes) {
    unknown.push_back(make_frame(kTpdo1BaseId + valve, position));  // a valve sending positions
  }
  for (const std::uint8_t encoder : kEncoderNodes) {
    unknown.push_back(make_frame(kTpdo2BaseId + encoder, status));  // an encoder as a valve
    unknown.push_back(make_frame(kRpdo1BaseId + encoder, std::array<std::uint8_t, 5>{}));
  }
  unknown.push_back(make_frame(kTpdo1BaseId + kControllerNode, position));
  std::vector<CanFrame> unexpected{
      // Our own node id from someone else: a second controller (or a spoof) on the bus.
      make_frame(heartbeat_id(kControllerNode), std::array<std::uint8_t, 1>{0x05}),
      make_frame(emergency_id(kControllerNode), std::array<std::uint8_t, 8>{0x00, 0x10, 1}),
      // Frames only this controller sends: another master.
      make_frame(kNmtId, std::array<std::uint8_t, 2>{0x02, 0x00}),
      make_frame(kSyncId, std::array<std::uint8_t, 1>{7}),
      make_frame(valve_demand_id(Joint::Boom), std::array<std::uint8_t, 5>{0, 0, 1, 0, counter}),
  };
  for (const CanFrame& frame : unknown) {
    rig.inject(frame);
  }
  for (const CanFrame& frame : unexpected) {
    rig.inject(frame);
  }
  EXPECT_EQ(drain(rig.controller, rig.clock.now_ns()), unknown.size() + unexpected.size());
  EXPECT_EQ(rig.controller.rejects()[RejectReason::UnknownId], unknown.size());
  EXPECT_EQ(rig.controller.rejects()[RejectReason::UnexpectedId], unexpected.size());
  expect_controller_untouched(rig.controller);
  EXPECT_EQ(rig.controller.sync_counter(), counter);  // a foreign SYNC does not move ours
}

TEST(ControllerBusTrust, TheSamePayloadsFromTheRightNodesAreAccepted) {
  // Positive control: the payloads above are well-formed; only their source made them rejects.
  IntruderRig rig;
  (void)rig.controller.send_sync();
  std::uint64_t sent = 0;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    for (const CanFrame& frame :
         remote_node_frames(kEncoderNodes[i], rig.controller.sync_counter())) {
      if (frame.id != kTpdo2BaseId + kEncoderNodes[i]) {  // encoders send no valve status
        rig.inject(frame);
        ++sent;
      }
    }
    for (const CanFrame& frame :
         remote_node_frames(kValveNodes[i], rig.controller.sync_counter())) {
      if (frame.id != kTpdo1BaseId + kValveNodes[i]) {  // valves send no positions
        rig.inject(frame);
        ++sent;
      }
    }
  }
  EXPECT_EQ(drain(rig.controller, rig.clock.now_ns()), sent);
  EXPECT_EQ(rig.controller.rejects().total(), 0U);
  EXPECT_EQ(rig.controller.frames_accepted(), sent);
  EXPECT_TRUE(rig.controller.cycle_complete());
  for (const NodeStatus& node : rig.controller.node_status()) {
    EXPECT_TRUE(node.heard);
    EXPECT_TRUE(node.in_error);
  }
}

TEST(PlantBusTrust, FramesFromUnknownNodesAreIgnoredAndCounted) {
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle({1000.0, 500.0, 100.0}, ValveMode::Active));
  const std::uint64_t rejects_before = rig.plant.rejects().total();
  const ValveCommand boom_before = rig.plant.valve(Joint::Boom);
  std::uint64_t sent = 0;
  for (const std::uint8_t node : unknown_nodes()) {
    for (const CanFrame& frame : remote_node_frames(node, rig.plant.last_sync_counter())) {
      rig.inject(frame);
      ++sent;
    }
    // A demand addressed to a valve node that does not exist here.
    rig.inject(make_frame(
        kRpdo1BaseId + node,
        std::array<std::uint8_t, 5>{0x10, 0x00, 0x02, 0x00, rig.plant.last_sync_counter()}));
    ++sent;
  }
  EXPECT_EQ(drain(rig.plant, rig.clock.now_ns()), sent);
  EXPECT_EQ(rig.plant.rejects()[RejectReason::UnknownId], sent);
  EXPECT_EQ(rig.plant.rejects().total() - rejects_before, sent);
  EXPECT_EQ(rig.plant.controller_heartbeat_age_ns(), kNeverSeen_ns);
  const ValveCommand& boom = rig.plant.valve(Joint::Boom);
  EXPECT_EQ(boom.torque_Nm, boom_before.torque_Nm);
  EXPECT_EQ(boom.sync_counter, boom_before.sync_counter);
  EXPECT_EQ(boom.mode, ValveMode::Active);
}

TEST(PlantBusTrust, DeviceIdsAndPdosFromOthersAreIgnoredAndCounted) {
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle({1000.0, 500.0, 100.0}, ValveMode::Active));
  const std::uint64_t rejects_before = rig.plant.rejects()[RejectReason::UnexpectedId];
  std::uint64_t sent = 0;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    // Another device claiming one of the emulated node ids, and PDOs only the plant produces.
    for (const std::uint8_t node : {kEncoderNodes[i], kValveNodes[i]}) {
      for (const CanFrame& frame : remote_node_frames(node, rig.plant.last_sync_counter())) {
        const std::uint32_t base = frame.id & 0x780U;
        const bool valid_role = (base == kTpdo1BaseId && node == kEncoderNodes[i]) ||
                                (base == kTpdo2BaseId && node == kValveNodes[i]) ||
                                base == kHeartbeatBaseId || base == kEmergencyBaseId;
        if (valid_role) {
          rig.inject(frame);
          ++sent;
        }
      }
    }
  }
  ASSERT_EQ(sent, 3U * 6U);
  EXPECT_EQ(drain(rig.plant, rig.clock.now_ns()), sent);
  EXPECT_EQ(rig.plant.rejects()[RejectReason::UnexpectedId] - rejects_before, sent);
  // A device heartbeat is not the controller's: the controller stays unheard.
  EXPECT_EQ(rig.plant.controller_heartbeat_age_ns(), kNeverSeen_ns);
  for (std::size_t i = 0; i < kJointCount; ++i) {
    EXPECT_EQ(rig.plant.valve(static_cast<Joint>(i)).mode, ValveMode::Active) << i;
  }
}

TEST(BusTrustLimits, SpoofedEncoderSampleWinsButTheRealOneIsCountedAsRepeated) {
  // Classic CAN carries no sender authentication: a spoofed encoder PDO on the right id with the
  // current SYNC counter is indistinguishable from the encoder's. What remains visible is the
  // real encoder's answer, which arrives second and is counted as repeated_counter.
  IntruderRig rig;
  (void)rig.plant.poll(rig.clock.now_ns());  // boot-up heartbeats
  (void)rig.controller.poll(rig.clock.now_ns());
  (void)rig.controller.send_sync();
  const std::uint8_t counter = rig.controller.sync_counter();
  const std::array<std::uint8_t, 6> spoof{0x00, 0x40, 0x00, 0x00, kEncoderStatusValid, counter};
  rig.inject(make_frame(encoder_position_id(Joint::Stick), spoof));  // 0x4000 counts = π/4
  rig.plant.set_positions({0.0, -1.0, 0.0});
  (void)rig.plant.poll(rig.clock.now_ns());
  (void)rig.controller.poll(rig.clock.now_ns());
  EXPECT_TRUE(rig.controller.cycle_complete());
  EXPECT_EQ(rig.controller.encoder(Joint::Stick).position_counts, 0x4000);
  EXPECT_EQ(rig.controller.rejects()[RejectReason::RepeatedCounter], 1U);
}

TEST(BusTrustLimits, ForeignSyncMakesTheControllersDemandsStaleAtTheValves) {
  // The valve drivers follow the latest SYNC from anyone. A foreign SYNC between the controller's
  // SYNC and its demands makes those demands stale; the valves keep their previous command until
  // the command timeout puts them to Hold. The controller ignores the foreign SYNC.
  IntruderRig rig;
  ASSERT_TRUE(rig.cycle({1000.0, 500.0, 100.0}, ValveMode::Active));
  (void)rig.controller.send_sync();
  (void)rig.plant.poll(rig.clock.now_ns());
  ASSERT_TRUE(rig.controller.poll(rig.clock.now_ns()).complete);
  const std::uint8_t foreign = next_sync_counter(next_sync_counter(rig.controller.sync_counter()));
  rig.inject(make_frame(kSyncId, std::array<std::uint8_t, 1>{foreign}));
  (void)rig.plant.poll(rig.clock.now_ns());
  EXPECT_EQ(rig.plant.last_sync_counter(), foreign);
  const std::uint64_t stale_before = rig.plant.rejects()[RejectReason::StaleCounter];
  (void)rig.controller.send_torque_demands({2000.0, 600.0, 200.0}, ValveMode::Active);
  (void)rig.plant.poll(rig.clock.now_ns());
  EXPECT_EQ(rig.plant.rejects()[RejectReason::StaleCounter] - stale_before, kJointCount);
  EXPECT_EQ(rig.plant.valve(Joint::Boom).torque_Nm, 1000.0);  // the previous demand
  (void)rig.controller.poll(rig.clock.now_ns());
  EXPECT_GE(rig.controller.rejects()[RejectReason::UnexpectedId], 1U);  // the foreign SYNC
  EXPECT_GE(rig.controller.rejects()[RejectReason::StaleCounter], 1U);  // answers to it
  rig.clock.advance(11'000'000);                                        // > 10 ms timeout
  (void)rig.plant.poll(rig.clock.now_ns());
  for (std::size_t i = 0; i < kJointCount; ++i) {
    EXPECT_EQ(rig.plant.valve(static_cast<Joint>(i)).mode, ValveMode::Hold) << i;
  }
}

}  // namespace
}  // namespace exc::hal::reliability
