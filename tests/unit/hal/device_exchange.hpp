#pragma once
// The device-level exchange between ControllerBus and PlantBus over any pair of CanPorts that
// reach each other: SYNC → encoder TPDOs → valve RPDOs cycles, NMT, heartbeats, EMCY, valve
// command timeout, stale/repeated/corrupted frames rejected and counted. Used unchanged over the
// MemoryBus (unit), SocketCAN (uml) and the UDP tunnel (hil).
//
// Time only moves through clock.sleep_until(), so the same code runs on a SimulatedClock (which
// jumps) and on a MonotonicClock (which sleeps). Waits are bounded by `wait_budget_ns`.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "exc/hal/can_port.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/controller_bus.hpp"
#include "exc/hal/plant_bus.hpp"

namespace exc::hal::testing {

struct DeviceExchangeOptions {
  std::int64_t step_ns = 100'000;                ///< time between two polls while waiting
  std::int64_t wait_budget_ns = 500'000'000;     ///< longest wait for any one event
  int cycles = 300;                              ///< SYNC cycles (> 240: the counter wraps)
  std::int64_t command_timeout_ns = 20'000'000;  ///< plant valve command timeout
  /// Allowed heartbeat age beyond the 100 ms producer period (transport latency, scheduling);
  /// a missed heartbeat would show as a full extra period.
  std::int64_t heartbeat_slack_ns = 50'000'000;
};

inline void run_device_exchange(CanPort& controller_side, CanPort& plant_side, Clock& clock,
                                const DeviceExchangeOptions& options = {}) {
  PlantBusConfig config;
  config.command_timeout_ns = options.command_timeout_ns;
  ControllerBus controller(controller_side, clock);
  PlantBus plant(plant_side, clock, config);
  constexpr std::array<Joint, kJointCount> kJoints{Joint::Boom, Joint::Stick, Joint::Bucket};

  // Poll both sides until done() or the budget is spent.
  auto pump = [&](auto done) {
    const std::int64_t end_ns = clock.now_ns() + options.wait_budget_ns;
    for (;;) {
      (void)plant.poll(clock.now_ns());
      (void)controller.poll(clock.now_ns());
      if (done()) {
        return true;
      }
      if (clock.now_ns() > end_ns) {
        return false;
      }
      clock.sleep_until(clock.now_ns() + options.step_ns);
    }
  };
  auto plant_saw_current_sync = [&] {
    return plant.last_sync_counter() == controller.sync_counter();
  };

  // Boot-up: every device announces itself.
  ASSERT_TRUE(pump([&] {
    for (const NodeStatus& node : controller.node_status()) {
      if (!node.heard) {
        return false;
      }
    }
    return true;
  })) << "boot-up heartbeats not received";

  // Pre-operational devices send no PDOs.
  ASSERT_EQ(controller.send_sync(), SendStatus::Ok);
  ASSERT_TRUE(pump(plant_saw_current_sync));
  for (int i = 0; i < 10; ++i) {
    clock.sleep_until(clock.now_ns() + options.step_ns);
    (void)plant.poll(clock.now_ns());
    (void)controller.poll(clock.now_ns());
  }
  EXPECT_FALSE(controller.cycle_complete());

  ASSERT_EQ(controller.send_nmt(NmtCommand::Start), SendStatus::Ok);
  ASSERT_TRUE(pump([&] {
    for (Joint joint : kJoints) {
      if (plant.encoder_state(joint) != NmtState::Operational ||
          plant.valve_state(joint) != NmtState::Operational) {
        return false;
      }
    }
    return true;
  }));

  // Closed-loop style cycles: positions in, torques out.
  bool wrapped = false;
  std::uint8_t previous_counter = controller.sync_counter();
  for (int k = 0; k < options.cycles; ++k) {
    const double s = 0.01 * k;
    const std::array<double, kJointCount> position_rad{0.5 * std::sin(s), -1.2 + 0.3 * std::cos(s),
                                                       -0.8 + 0.5 * std::sin(2 * s)};
    const std::array<double, kJointCount> torque_Nm{3.0e5 * std::sin(s), -1.0e5 * std::cos(s),
                                                    7.9e4 * std::sin(3 * s)};
    plant.set_positions(position_rad);
    ASSERT_EQ(controller.send_sync(), SendStatus::Ok);
    wrapped = wrapped || (previous_counter == kSyncCounterMax && controller.sync_counter() == 1);
    previous_counter = controller.sync_counter();
    ASSERT_TRUE(pump([&] { return controller.cycle_complete(); })) << "cycle " << k;
    for (Joint joint : kJoints) {
      const EncoderSample& sample = controller.encoder(joint);
      EXPECT_TRUE(sample.usable());
      EXPECT_EQ(sample.sync_counter, controller.sync_counter());
      EXPECT_NEAR(sample.position_rad(), position_rad[index(joint)], kRadPerCount / 2 + 1e-12);
    }
    ASSERT_EQ(controller.send_torque_demands(torque_Nm, ValveMode::Active), SendStatus::Ok);
    ASSERT_TRUE(pump([&] {
      for (Joint joint : kJoints) {
        if (plant.valve(joint).sync_counter != controller.sync_counter()) {
          return false;
        }
      }
      return true;
    })) << "cycle "
        << k;
    for (Joint joint : kJoints) {
      const ValveCommand& valve = plant.valve(joint);
      EXPECT_EQ(valve.mode, ValveMode::Active);
      EXPECT_NEAR(valve.effective_torque_Nm(), torque_Nm[index(joint)],
                  kTorqueScale_Nm_per_lsb[index(joint)] / 2 + 1e-9);
      EXPECT_LT(plant.demand_age_ns(joint), options.wait_budget_ns + options.step_ns);
    }
  }
  EXPECT_TRUE(options.cycles <= 240 || wrapped) << "the SYNC counter never wrapped 240 → 1";
  ASSERT_EQ(controller.rejects().total(), 0U);
  ASSERT_EQ(plant.rejects().total(), 0U);

  // Stale, repeated and corrupted encoder frames, injected on the plant side of the bus.
  const std::int32_t good_counts = controller.encoder(Joint::Boom).position_counts;
  const std::uint8_t counter = controller.sync_counter();
  const std::uint8_t older =
      counter == 1 ? kSyncCounterMax : static_cast<std::uint8_t>(counter - 1);
  CanFrame stale = encode(EncoderPosition{Joint::Boom, 1000, kEncoderStatusValid, older}).value;
  CanFrame repeated =
      encode(EncoderPosition{Joint::Boom, 2000, kEncoderStatusValid, counter}).value;
  CanFrame wrong_dlc = repeated;
  wrong_dlc.dlc = 7;
  CanFrame reserved = repeated;
  reserved.data[4] = 0x41;
  for (const CanFrame& frame : {stale, repeated, wrong_dlc, reserved}) {
    ASSERT_EQ(plant_side.send(frame), SendStatus::Ok);
  }
  ASSERT_TRUE(pump([&] { return controller.rejects().total() >= 4; }));
  EXPECT_EQ(controller.rejects()[RejectReason::StaleCounter], 1U);
  EXPECT_EQ(controller.rejects()[RejectReason::RepeatedCounter], 1U);
  EXPECT_EQ(controller.rejects()[RejectReason::WrongDlc], 1U);
  EXPECT_EQ(controller.rejects()[RejectReason::ReservedBitsSet], 1U);
  EXPECT_EQ(controller.encoder(Joint::Boom).position_counts, good_counts);

  // A silent encoder leaves the cycle incomplete; the others are still fresh.
  plant.set_encoder_silent(Joint::Stick, true);
  ASSERT_EQ(controller.send_sync(), SendStatus::Ok);
  ASSERT_TRUE(pump([&] {
    return controller.encoder(Joint::Boom).fresh && controller.encoder(Joint::Bucket).fresh;
  }));
  for (int i = 0; i < 10; ++i) {
    clock.sleep_until(clock.now_ns() + options.step_ns);
    (void)plant.poll(clock.now_ns());
    (void)controller.poll(clock.now_ns());
  }
  EXPECT_FALSE(controller.cycle_complete());
  EXPECT_FALSE(controller.encoder(Joint::Stick).fresh);
  plant.set_encoder_silent(Joint::Stick, false);

  // Non-finite demand: that valve is held instead; beyond the limit: saturated.
  ASSERT_EQ(controller.send_torque_demands({std::numeric_limits<double>::quiet_NaN(), 1.0e9, -10.0},
                                           ValveMode::Active),
            SendStatus::Ok);
  ASSERT_TRUE(
      pump([&] { return plant.valve(Joint::Bucket).sync_counter == controller.sync_counter(); }));
  EXPECT_EQ(plant.valve(Joint::Boom).mode, ValveMode::Hold);
  EXPECT_EQ(plant.valve(Joint::Boom).effective_torque_Nm(), 0.0);
  EXPECT_EQ(plant.valve(Joint::Stick).torque_Nm, kTorqueLimits_Nm[1]);
  EXPECT_EQ(plant.valve(Joint::Bucket).mode, ValveMode::Active);
  EXPECT_EQ(controller.rejects()[RejectReason::NonFiniteValue], 1U);
  EXPECT_EQ(controller.rejects()[RejectReason::ValueOutOfRange], 1U);

  // The controller's heartbeat reaches the devices.
  ASSERT_EQ(controller.send_heartbeat(NmtState::Operational), SendStatus::Ok);
  ASSERT_TRUE(pump([&] { return plant.controller_heartbeat_age_ns() != kNeverSeen_ns; }));
  EXPECT_EQ(plant.controller_state(), NmtState::Operational);

  // No more demands: every valve times out into Hold and says so by EMCY and status TPDO.
  ASSERT_TRUE(pump([&] {
    for (Joint joint : kJoints) {
      const NodeStatus& node = controller.valve_node_status(joint);
      if (!node.in_error || node.last_emergency.error_code != kEmcyRpdoTimeout) {
        return false;
      }
    }
    return true;
  }));
  for (Joint joint : kJoints) {
    EXPECT_TRUE(plant.valve(joint).command_timeout);
    EXPECT_EQ(plant.valve(joint).mode, ValveMode::Hold);
  }
  ASSERT_EQ(controller.send_sync(), SendStatus::Ok);  // status TPDO goes out on the next SYNC
  ASSERT_TRUE(pump([&] {
    for (Joint joint : kJoints) {
      if (!controller.valve_status_received(joint) ||
          !controller.valve_status(joint).command_timeout) {
        return false;
      }
    }
    return true;
  }));

  // Heartbeats: every device reports Operational, and ages stay within the producer period.
  ASSERT_TRUE(pump([&] {
    for (const NodeStatus& node : controller.node_status()) {
      if (node.state != NmtState::Operational) {
        return false;
      }
    }
    return true;
  }));
  // After 2.5 producer periods, no node's heartbeat is older than one period plus a margin for
  // transport latency (the margin never accepts a missing heartbeat: that would be > 2 periods).
  const std::int64_t quiet_until_ns = clock.now_ns() + 5 * config.heartbeat_period_ns / 2;
  (void)pump([&] { return clock.now_ns() >= quiet_until_ns; });
  for (const NodeStatus& node : controller.node_status()) {
    EXPECT_LE(controller.heartbeat_age_ns(node.node),
              config.heartbeat_period_ns + options.heartbeat_slack_ns)
        << "node " << static_cast<int>(node.node);
  }
  EXPECT_EQ(controller.heartbeat_age_ns(0x30), kNeverSeen_ns);

  // Commanding again clears the timeout (EMCY 0x0000).
  ASSERT_EQ(controller.send_torque_demands({1000.0, 1000.0, 1000.0}, ValveMode::Active),
            SendStatus::Ok);
  ASSERT_TRUE(pump([&] {
    for (Joint joint : kJoints) {
      if (controller.valve_node_status(joint).in_error) {
        return false;
      }
    }
    return true;
  }));
  for (Joint joint : kJoints) {
    EXPECT_FALSE(plant.valve(joint).command_timeout);
    EXPECT_EQ(plant.valve(joint).mode, ValveMode::Active);
  }

  // NMT Stop for one encoder: it falls silent, its heartbeat says Stopped.
  ASSERT_EQ(controller.send_nmt(NmtCommand::Stop, encoder_node(Joint::Bucket)), SendStatus::Ok);
  ASSERT_TRUE(pump(
      [&] { return controller.encoder_node_status(Joint::Bucket).state == NmtState::Stopped; }));
  EXPECT_EQ(plant.encoder_state(Joint::Boom), NmtState::Operational);

  EXPECT_EQ(plant.rejects().total(), 0U);
  EXPECT_EQ(controller.rejects().total(), 6U);
}

}  // namespace exc::hal::testing
