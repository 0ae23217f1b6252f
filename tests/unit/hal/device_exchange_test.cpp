// ControllerBus + PlantBus over the MemoryBus on simulated time.
#include <gtest/gtest.h>

#include "device_exchange.hpp"
#include "exc/hal/memory_bus.hpp"

namespace exc::hal {
namespace {

TEST(DeviceExchange, OverMemoryBus) {
  SimulatedClock clock(1'000'000'000);
  MemoryBus bus;
  auto& controller_side = bus.add_endpoint(clock);
  auto& plant_side = bus.add_endpoint(clock);
  testing::run_device_exchange(controller_side, plant_side, clock);
  EXPECT_EQ(bus.overflows(), 0U);
}

TEST(DeviceExchange, OverMemoryBusOnTheMonotonicClock) {
  // The same exchange on real time, as the SocketCAN and UDP bindings run it (about 0.5 s).
  MonotonicClock clock;
  MemoryBus bus;
  auto& controller_side = bus.add_endpoint(clock);
  auto& plant_side = bus.add_endpoint(clock);
  testing::DeviceExchangeOptions options;
  options.step_ns = 200'000;
  testing::run_device_exchange(controller_side, plant_side, clock, options);
}

TEST(DeviceExchange, TheNetworksRetriesAndBootTimeReachTheBoot) {
  SimulatedClock clock(0);
  MemoryBus bus;
  auto& controller_side = bus.add_endpoint(clock);
  NetworkConfig network;
  network.sdo_retries = 0;
  network.boot_time_ms = 1500;
  const NetworkPlanResult plan = make_network_plan(network);
  ASSERT_TRUE(plan.ok()) << plan.error;
  const ControllerBus controller(controller_side, clock, plan.plan);
  EXPECT_EQ(controller.boot().config().sdo_retries, 0U);
  EXPECT_EQ(controller.boot().config().boot_time_ns, 1'500'000'000);
}

/// Lockstep-style setup in Operational from the start (devices that start themselves; no boot:
/// the process data exchange alone).
struct Rig {
  SimulatedClock clock{0};
  MemoryBus bus;
  MemoryBus::Endpoint& controller_side = bus.add_endpoint(clock);
  MemoryBus::Endpoint& plant_side = bus.add_endpoint(clock);
  ControllerBus controller{controller_side, clock};
  PlantBus plant{plant_side, clock, [] {
                   PlantBusConfig config;
                   config.start_operational = true;
                   config.boot_stagger_ns = 0;
                   return config;
                 }()};

  /// One lockstep cycle: SYNC, encoders, demands; returns whether the cycle completed.
  bool cycle(const std::array<double, kJointCount>& torque_Nm) {
    (void)controller.send_sync();
    (void)plant.poll(clock.now_ns());
    const bool complete = controller.poll(clock.now_ns()).complete;
    (void)controller.send_torque_demands(torque_Nm, ValveMode::Active);
    (void)plant.poll(clock.now_ns());
    clock.advance(1'000'000);
    return complete;
  }
};

TEST(DeviceExchange, CorruptedFrameInFlightIsRejectedAndCounted) {
  Rig rig;
  (void)rig.plant.poll(0);  // boot-up heartbeats
  ASSERT_TRUE(rig.cycle({0, 0, 0}));
  // Corrupt the stick encoder's next frame: a high bit of 6004h flips on the wire, beyond the
  // position value's range (2^18 steps).
  int corrupted = 0;
  rig.bus.set_hook([&](CanFrame& frame, std::size_t, std::size_t) {
    if (frame.id == encoder_position_id(Joint::Stick) && corrupted == 0) {
      frame.data[2] |= 0x40;
      ++corrupted;
    }
    return FrameFate{};
  });
  EXPECT_FALSE(rig.cycle({0, 0, 0}));
  EXPECT_EQ(corrupted, 1);
  EXPECT_EQ(rig.controller.rejects()[RejectReason::ValueOutOfRange], 1U);
  EXPECT_FALSE(rig.controller.encoder(Joint::Stick).fresh);
  EXPECT_TRUE(rig.cycle({0, 0, 0}));
  EXPECT_EQ(rig.controller.rejects().total(), 1U);
}

TEST(DeviceExchange, DroppedEncoderFrameLeavesCycleIncomplete) {
  Rig rig;
  (void)rig.plant.poll(0);
  rig.bus.set_hook([&](CanFrame& frame, std::size_t, std::size_t) {
    FrameFate fate;
    fate.drop = frame.id == encoder_position_id(Joint::Bucket);
    return fate;
  });
  EXPECT_FALSE(rig.cycle({0, 0, 0}));
  EXPECT_TRUE(rig.controller.encoder(Joint::Boom).fresh);
  EXPECT_FALSE(rig.controller.encoder(Joint::Bucket).fresh);
}

TEST(DeviceExchange, DelayedEncoderFramesArriveStaleAndAreRejected) {
  Rig rig;
  (void)rig.plant.poll(0);
  ASSERT_TRUE(rig.cycle({0, 0, 0}));
  bool delayed = false;
  rig.bus.set_hook([&](CanFrame& frame, std::size_t, std::size_t) {
    FrameFate fate;
    if (frame.id == encoder_position_id(Joint::Boom) && !delayed) {
      fate.delay_ns = 500'000;  // due after the controller has polled this cycle
      delayed = true;
    }
    return fate;
  });
  // The late boom frame also holds back the stick and bucket frames queued behind it.
  EXPECT_FALSE(rig.cycle({0, 0, 0}));
  EXPECT_FALSE(rig.controller.encoder(Joint::Stick).fresh);
  EXPECT_EQ(rig.controller.rejects().total(), 0U);
  // Next cycle: the three late frames arrived before this cycle's SYNC and are rejected as stale
  // (by their receive time, no counter needed); the fresh ones behind them complete the cycle.
  EXPECT_TRUE(rig.cycle({0, 0, 0}));
  EXPECT_EQ(rig.controller.rejects()[RejectReason::Stale], 3U);
  EXPECT_EQ(rig.controller.rejects().total(), 3U);
}

TEST(PlantBus, MalformedDemandsAreRefusedAndTheLastGoodOneKept) {
  Rig rig;
  (void)rig.plant.poll(0);
  ASSERT_TRUE(rig.cycle({50.0, 50.0, 50.0}));
  ASSERT_TRUE(rig.cycle({100.0, 100.0, 100.0}));
  // The old profile's 5-byte demand: the valve's RPDO maps 4 bytes (6040h, 2100h).
  CanFrame five = encode(ValveDemand{Joint::Boom, 5000.0, ValveMode::Active}).value;
  five.dlc = 5;
  (void)rig.controller_side.send(five);
  (void)rig.plant.poll(rig.clock.now_ns());
  EXPECT_EQ(rig.plant.rejects()[RejectReason::WrongDlc], 1U);
  EXPECT_EQ(rig.plant.valve(Joint::Boom).torque_Nm, 100.0);
  // Event-driven RPDO: a second good demand in the same cycle takes effect (the latest wins).
  // (The codec scales by the machine's 2101h; without a boot only the boom's, 20 N·m per LSB,
  // is also the dictionary default.)
  (void)rig.controller_side.send(encode(ValveDemand{Joint::Boom, 300.0, ValveMode::Active}).value);
  (void)rig.plant.poll(rig.clock.now_ns());
  EXPECT_EQ(rig.plant.valve(Joint::Boom).torque_Nm, 300.0);
  EXPECT_EQ(rig.plant.rejects().total(), 1U);
}

TEST(PlantBus, PreOperationalValvesRefuseDemandsAndHold) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock);
  ControllerBus controller(a, clock);
  PlantBusConfig config;
  config.boot_stagger_ns = 0;
  PlantBus plant(b, clock, config);
  (void)plant.poll(0);
  (void)controller.send_sync();
  (void)plant.poll(0);
  EXPECT_FALSE(controller.poll(0).complete);
  (void)controller.send_torque_demands({1.0, 1.0, 1.0}, ValveMode::Active);
  (void)plant.poll(0);
  EXPECT_EQ(plant.rejects()[RejectReason::NotOperational], 3U);
  for (std::size_t j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(plant.valve(static_cast<Joint>(j)).mode, ValveMode::Hold);
  }
}

TEST(PlantBus, ValveFaultForcesHoldAndSendsEmergency) {
  Rig rig;
  (void)rig.plant.poll(0);
  ASSERT_TRUE(rig.cycle({100.0, 100.0, 100.0}));
  rig.plant.set_valve_fault(Joint::Stick, true);
  EXPECT_EQ(rig.plant.valve(Joint::Stick).mode, ValveMode::Hold);
  (void)rig.cycle({100.0, 100.0, 100.0});
  (void)rig.controller.poll(rig.clock.now_ns());
  EXPECT_TRUE(rig.controller.valve_node_status(Joint::Stick).in_error);
  EXPECT_EQ(rig.controller.valve_node_status(Joint::Stick).last_emergency.error_code,
            kEmcyDeviceHardware);
  EXPECT_EQ(rig.plant.valve(Joint::Stick).mode, ValveMode::Hold);
  EXPECT_EQ(rig.plant.valve(Joint::Boom).mode, ValveMode::Active);
}

TEST(PlantBus, ControllerHeartbeatLossHoldsValves) {
  // The valves watch the manager's heartbeat (their 1016h sub 1: node 0x01, 300 ms). The manager
  // sends its boot-up message and one heartbeat, then none (its 1017h set to 0) while its
  // demands keep coming: the valves hold 300 ms after the last one, with EMCY 8130h.
  Rig rig;
  (void)rig.plant.poll(0);
  (void)rig.controller.service();  // boot-up message of 0x701
  rig.clock.advance(100'000'000);
  (void)rig.controller.service();  // its first heartbeat (1017h = 100 ms)
  (void)rig.plant.poll(rig.clock.now_ns());
  ASSERT_NE(rig.plant.controller_heartbeat_age_ns(), kNeverSeen_ns);
  rig.controller.manager().storage().comm.heartbeat_producer_ms = 0;
  int cycles_to_hold = 0;
  for (int k = 1; k <= 500 && cycles_to_hold == 0; ++k) {
    (void)rig.cycle({1.0, 1.0, 1.0});
    if (rig.plant.valve(Joint::Boom).mode == ValveMode::Hold) {
      cycles_to_hold = k;
    }
  }
  EXPECT_GT(cycles_to_hold, 290);  // 300 ms after the last heartbeat, ± a cycle
  EXPECT_LE(cycles_to_hold, 305);
  for (std::size_t j = 0; j < kJointCount; ++j) {
    EXPECT_TRUE(rig.plant.valve(static_cast<Joint>(j)).manager_lost);
  }
  (void)rig.controller.poll(rig.clock.now_ns());
  EXPECT_EQ(rig.controller.valve_node_status(Joint::Stick).last_error_code, kEmcyHeartbeatLost);
  EXPECT_GT(rig.plant.controller_heartbeat_age_ns(), 300'000'000);
}

TEST(PlantBus, NonFinitePositionIsReportedAsEncoderError) {
  Rig rig;
  (void)rig.plant.poll(0);
  rig.plant.set_positions({0.1, std::numeric_limits<double>::quiet_NaN(), 0.2});
  EXPECT_TRUE(rig.cycle({0, 0, 0}));
  EXPECT_TRUE(rig.controller.encoder(Joint::Boom).usable());
  EXPECT_FALSE(rig.controller.encoder(Joint::Stick).usable());
  EXPECT_TRUE(rig.controller.encoder(Joint::Stick).alarm);
  EXPECT_EQ(rig.controller.encoder_node_status(Joint::Stick).last_error_code, kEmcySensor);
  EXPECT_EQ(rig.plant.encoder_device(Joint::Stick).storage().app.alarms,
            kEncoderAlarmPositionError);
}

TEST(PlantBus, EncoderFaultIsReportedByEmergencyAndAlarm) {
  Rig rig;
  (void)rig.plant.poll(0);
  rig.plant.set_encoder_error(Joint::Boom, true);
  EXPECT_TRUE(rig.cycle({0, 0, 0}));
  EXPECT_FALSE(rig.controller.encoder(Joint::Boom).usable());
  EXPECT_TRUE(rig.controller.encoder(Joint::Stick).usable());
  EXPECT_TRUE(rig.controller.encoder_node_status(Joint::Boom).in_error);
  EXPECT_EQ(rig.controller.encoder_node_status(Joint::Boom).last_emergency.error_code, kEmcySensor);
  rig.plant.set_encoder_error(Joint::Boom, false);
  EXPECT_TRUE(rig.cycle({0, 0, 0}));
  EXPECT_TRUE(rig.cycle({0, 0, 0}));
  EXPECT_TRUE(rig.controller.encoder(Joint::Boom).usable());
  EXPECT_FALSE(rig.controller.encoder_node_status(Joint::Boom).in_error);
  EXPECT_EQ(rig.controller.encoder_node_status(Joint::Boom).emergency_count, 1U);
}

TEST(ControllerBus, FramesOnlyTheControllerSendsAreUnexpected) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock);
  ControllerBus controller(a, clock);
  (void)b.send(encode(SyncMessage{3}).value);
  (void)b.send(encode(NmtMessage{NmtCommand::Start, 0}).value);
  (void)b.send(encode(ValveDemand{Joint::Boom, 0.0, ValveMode::Hold}).value);
  (void)b.send(encode(Heartbeat{kControllerNode, NmtState::Operational}).value);
  CanFrame unknown;
  unknown.id = 0x555;
  (void)b.send(unknown);
  (void)controller.poll(0);
  EXPECT_EQ(controller.rejects()[RejectReason::UnexpectedId], 4U);
  EXPECT_EQ(controller.rejects()[RejectReason::UnknownId], 1U);
}

// An error followed by a report of the missing controller (8130h) in the same poll: the latest
// code is 8130h, but the other error stays counted and pending until the error reset (so the
// supervisor does not take it for an absence report, docs/safety.md "Emergency").
TEST(ControllerBus, AnErrorStaysPendingBehindAnAbsenceReportUntilTheErrorReset) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& a = bus.add_endpoint(clock);
  auto& b = bus.add_endpoint(clock);
  ControllerBus controller(a, clock);
  const std::uint8_t valve = kValveNodes[0];
  (void)b.send(encode(Emergency{valve, 0x2310, kErrorRegisterGeneric, {}}).value);
  (void)b.send(encode(Emergency{valve, kEmcyHeartbeatLost, kErrorRegisterGeneric, {}}).value);
  (void)controller.poll(0);
  const NodeStatus& status = controller.valve_node_status(Joint::Boom);
  EXPECT_EQ(status.emergency_count, 2U);
  EXPECT_EQ(status.last_error_code, kEmcyHeartbeatLost);
  EXPECT_EQ(status.other_emergency_count, 1U);
  EXPECT_EQ(status.last_other_error_code, 0x2310);
  EXPECT_TRUE(status.other_error_pending);
  (void)b.send(encode(Emergency{valve, kEmcyRpdoTimeout, kErrorRegisterGeneric, {}}).value);
  (void)controller.poll(0);
  EXPECT_EQ(status.other_emergency_count, 1U) << "8250h is an absence report";
  EXPECT_TRUE(status.other_error_pending);
  (void)b.send(encode(Emergency{valve, kEmcyNoError, 0, {}}).value);
  (void)controller.poll(0);
  EXPECT_FALSE(status.in_error);
  EXPECT_FALSE(status.other_error_pending);
}

}  // namespace
}  // namespace exc::hal
