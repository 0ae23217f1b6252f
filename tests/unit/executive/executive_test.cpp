// The executive on a MemoryBus against the emulated devices (PlantBus), on simulated time: the
// state sequence to RUN, Hold before RUN, a missing encoder → FAULT → Hold, the trajectory start
// from the measured pose, and no allocation per cycle.
#include "exc/fw/executive.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "exc/hal/memory_bus.hpp"
#include "exc/hal/plant_bus.hpp"
#include "exc/test/allocation_counter.hpp"

namespace {

using exc::fw::CommandMode;
using exc::fw::Executive;
using exc::fw::ExecutiveConfig;
using exc::fw::SupervisorState;
using exc::fw::Vec3;
using exc::hal::Joint;
using exc::hal::ValveMode;

/// A law that returns a fixed small torque and counts its calls.
class CountingLaw final : public exc::fw::ControlLaw {
 public:
  Vec3 update(const exc::fw::JointState& state, const exc::fw::JointReference& reference,
              double /*period_s*/) noexcept override {
    ++updates;
    last_state = state;
    last_reference = reference;
    return Vec3(1000.0, -500.0, 100.0);
  }
  void reset() noexcept override { ++resets; }
  [[nodiscard]] const char* name() const noexcept override { return "counting"; }

  int updates = 0;
  int resets = 0;
  exc::fw::JointState last_state;
  exc::fw::JointReference last_reference;
};

constexpr std::int64_t kPeriod_ns = 1'000'000;
const std::array<double, 3> kPose{0.25, -1.0, -1.2};

struct Rig {
  exc::hal::SimulatedClock clock{1'000'000'000};
  exc::hal::MemoryBus bus;
  exc::hal::MemoryBus::Endpoint& ecu_port = bus.add_endpoint(clock);
  exc::hal::MemoryBus::Endpoint& device_port = bus.add_endpoint(clock);
  exc::hal::ControllerBus controller{ecu_port, clock};
  exc::hal::PlantBus devices{device_port, clock};
  CountingLaw law;
  ExecutiveConfig config{};
  Executive executive{controller, clock, law, config};

  Rig() { devices.set_positions(kPose); }

  /// One cycle in the lockstep order.
  void cycle() {
    const std::int64_t t = clock.now_ns();
    executive.begin_cycle(t);
    devices.poll(t);
    executive.collect(t + config.encoder_deadline_offset_ns);
    executive.finish_cycle();
    devices.poll(t);
    clock.advance(kPeriod_ns);
  }

  /// Cycles until `state` (at most `max_cycles`); true when reached.
  bool run_until(SupervisorState state, int max_cycles) {
    for (int i = 0; i < max_cycles; ++i) {
      cycle();
      if (executive.state() == state) {
        return true;
      }
    }
    return false;
  }
};

TEST(Executive, DefaultConfigurationIsValidAndBadFieldsAreNamed) {
  ExecutiveConfig config;
  EXPECT_TRUE(exc::fw::validate(config).empty());
  config.encoder_deadline_offset_ns = config.period_ns;
  EXPECT_NE(exc::fw::validate(config).find("encoder_deadline_offset_ns"), std::string_view::npos);
  config = ExecutiveConfig{};
  config.period_ns = 0;
  EXPECT_NE(exc::fw::validate(config).find("period_ns"), std::string_view::npos);
  config = ExecutiveConfig{};
  config.supervisor.overrun_window_cycles = exc::fw::kOverrunWindowCyclesMax + 1;
  EXPECT_NE(exc::fw::validate(config).find("overrun_window_cycles"), std::string_view::npos);
  config = ExecutiveConfig{};
  config.estimator.bandwidth_rad_s = -1.0;
  EXPECT_NE(exc::fw::validate(config).find("bandwidth"), std::string_view::npos);
}

TEST(Executive, GoesBootPreOperationalReadyRunInOrder) {
  Rig rig;
  std::vector<SupervisorState> sequence{rig.executive.state()};
  for (int i = 0; i < 100; ++i) {
    if (rig.executive.state() == SupervisorState::Ready && i == 50) {
      rig.executive.request_run();
    }
    rig.cycle();
    if (rig.executive.state() != sequence.back()) {
      sequence.push_back(rig.executive.state());
    }
  }
  const std::vector<SupervisorState> expected{SupervisorState::Boot,
                                              SupervisorState::PreOperational,
                                              SupervisorState::Ready, SupervisorState::Run};
  EXPECT_EQ(sequence, expected);
  // The NMT start reached the devices: encoders and valves are Operational.
  for (Joint joint : {Joint::Boom, Joint::Stick, Joint::Bucket}) {
    EXPECT_EQ(rig.devices.encoder_state(joint), exc::hal::NmtState::Operational);
    EXPECT_EQ(rig.devices.valve_state(joint), exc::hal::NmtState::Operational);
  }
  EXPECT_EQ(rig.executive.last_cycle().command_mode, CommandMode::Track);
  EXPECT_EQ(rig.executive.counters().cycles, 100U);
  // The controller's heartbeat went out (the devices heard it).
  EXPECT_NE(rig.devices.controller_heartbeat_age_ns(), exc::hal::kNeverSeen_ns);
}

TEST(Executive, HoldsAndNeverCallsTheLawBeforeRun) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(SupervisorState::Ready, 100));
  for (int i = 0; i < 200; ++i) {  // READY without a run request: stays there, holding
    rig.cycle();
    ASSERT_EQ(rig.executive.state(), SupervisorState::Ready);
    ASSERT_EQ(rig.executive.last_cycle().command_mode, CommandMode::Hold);
    for (Joint joint : {Joint::Boom, Joint::Stick, Joint::Bucket}) {
      ASSERT_TRUE(rig.devices.valve(joint).received);
      ASSERT_EQ(rig.devices.valve(joint).demanded_mode, ValveMode::Hold);
      ASSERT_EQ(rig.devices.valve(joint).effective_torque_Nm(), 0.0);
    }
  }
  EXPECT_EQ(rig.law.updates, 0);
  EXPECT_EQ(rig.executive.last_cycle().torque_Nm, Vec3::Zero());
}

TEST(Executive, RunStartsTheTrajectoryFromTheMeasuredPoseAndSendsTheLawsTorque) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(SupervisorState::Ready, 100));
  rig.executive.request_run();
  rig.cycle();
  ASSERT_EQ(rig.executive.state(), SupervisorState::Run);
  EXPECT_EQ(rig.law.resets, 1);
  EXPECT_EQ(rig.law.updates, 1);
  const exc::fw::CycleRecord& record = rig.executive.last_cycle();
  for (int i = 0; i < 3; ++i) {
    // One encoder count is 2.4e-5 rad.
    EXPECT_NEAR(record.reference.position_rad(i), kPose[static_cast<std::size_t>(i)], 3e-5);
    EXPECT_NEAR(record.state.position_rad(i), kPose[static_cast<std::size_t>(i)], 3e-5);
  }
  EXPECT_DOUBLE_EQ(record.trajectory_time_s, 0.0);
  // The devices received the law's torque (quantised by the PDO scaling: 20, 10, 4 N·m per LSB).
  EXPECT_EQ(rig.devices.valve(Joint::Boom).mode, ValveMode::Active);
  EXPECT_NEAR(rig.devices.valve(Joint::Boom).torque_Nm, 1000.0, 20.0);
  EXPECT_NEAR(rig.devices.valve(Joint::Stick).torque_Nm, -500.0, 10.0);
  EXPECT_NEAR(rig.devices.valve(Joint::Bucket).torque_Nm, 100.0, 4.0);
  rig.cycle();
  EXPECT_DOUBLE_EQ(rig.executive.last_cycle().trajectory_time_s, 1e-3);
  EXPECT_FALSE(rig.executive.last_cycle().rho_hat_valid);  // not an adaptive law
}

TEST(Executive, MissingEncoderFaultsAndHolds) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(SupervisorState::Ready, 100));
  rig.executive.request_run();
  rig.cycle();
  ASSERT_EQ(rig.executive.state(), SupervisorState::Run);
  const std::uint64_t incomplete_before = rig.executive.counters().incomplete_cycles;
  rig.devices.set_encoder_silent(Joint::Stick, true);
  const auto missing_max = rig.config.supervisor.encoder_missing_cycles_max;
  // Bridged by prediction for missing_max cycles, FAULT on the next one.
  for (std::uint32_t i = 0; i < missing_max; ++i) {
    rig.cycle();
    ASSERT_EQ(rig.executive.state(), SupervisorState::Run) << "cycle " << i;
    EXPECT_FALSE(rig.executive.last_cycle().sample_fresh[1]);
    EXPECT_TRUE(rig.executive.last_cycle().sample_fresh[0]);
  }
  rig.cycle();
  ASSERT_EQ(rig.executive.state(), SupervisorState::Fault);
  EXPECT_TRUE(exc::fw::has_fault(rig.executive.last_cycle().latched_faults,
                                 exc::fw::Fault::EncoderMissing));
  EXPECT_EQ(rig.executive.supervisor().first_fault().index, 1U);
  EXPECT_EQ(rig.executive.counters().incomplete_cycles - incomplete_before, missing_max + 1);
  EXPECT_EQ(rig.executive.counters().faults_raised, 1U);
  const int updates_at_fault = rig.law.updates;
  for (int i = 0; i < 50; ++i) {
    rig.cycle();
    ASSERT_EQ(rig.executive.state(), SupervisorState::Fault);
    for (Joint joint : {Joint::Boom, Joint::Stick, Joint::Bucket}) {
      ASSERT_EQ(rig.devices.valve(joint).demanded_mode, ValveMode::Hold);
      ASSERT_EQ(rig.devices.valve(joint).effective_torque_Nm(), 0.0);
    }
  }
  EXPECT_EQ(rig.law.updates, updates_at_fault);
  // The encoder comes back; a reset edge returns to PRE_OPERATIONAL, then READY (not RUN).
  rig.devices.set_encoder_silent(Joint::Stick, false);
  rig.executive.request_reset();
  rig.cycle();
  EXPECT_EQ(rig.executive.state(), SupervisorState::PreOperational);
  ASSERT_TRUE(rig.run_until(SupervisorState::Ready, 100));
  for (int i = 0; i < 20; ++i) {
    rig.cycle();
  }
  EXPECT_EQ(rig.executive.state(), SupervisorState::Ready);
}

TEST(Executive, StopIsTerminalAndHolds) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(SupervisorState::Ready, 100));
  rig.executive.request_run();
  rig.cycle();
  ASSERT_EQ(rig.executive.state(), SupervisorState::Run);
  rig.executive.request_stop();
  rig.cycle();
  EXPECT_EQ(rig.executive.state(), SupervisorState::Stopped);
  EXPECT_EQ(rig.devices.valve(Joint::Boom).demanded_mode, ValveMode::Hold);
  rig.executive.request_reset();
  rig.executive.request_run();
  rig.cycle();
  EXPECT_EQ(rig.executive.state(), SupervisorState::Stopped);
}

TEST(Executive, ReportedOverrunsFillTheWindowAndFault) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(SupervisorState::Ready, 100));
  const auto max = rig.config.supervisor.overruns_in_window_max;
  for (std::uint32_t i = 0; i <= max; ++i) {
    rig.executive.report_overrun();
    rig.cycle();
  }
  EXPECT_EQ(rig.executive.overruns_in_window(), max + 1);
  EXPECT_EQ(rig.executive.state(), SupervisorState::Fault);
  EXPECT_TRUE(exc::fw::has_fault(rig.executive.supervisor().latched_faults(),
                                 exc::fw::Fault::OverrunStorm));
  // The window forgets them after overrun_window_cycles cycles.
  for (std::uint32_t i = 0; i < rig.config.supervisor.overrun_window_cycles; ++i) {
    rig.cycle();
  }
  EXPECT_EQ(rig.executive.overruns_in_window(), 0U);
}

TEST(Executive, CyclesAllocateNothing) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(SupervisorState::Ready, 100));
  rig.executive.request_run();
  exc::test::AllocationGuard guard;
  for (int i = 0; i < 2000; ++i) {
    const std::int64_t t = rig.clock.now_ns();
    rig.executive.run_cycle(t);
    rig.devices.poll(t);
    rig.clock.advance(kPeriod_ns);
  }
  EXPECT_EQ(guard.allocations(), 0U);
}

}  // namespace
