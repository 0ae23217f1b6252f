// Unit tests of the supervisor: every transition, every fault's reaction and its bound in cycles,
// latching and reset, the first-fault record, configuration checks, no allocation in update().
#include "exc/fw/supervisor.hpp"

#include <gtest/gtest.h>

#include "exc/test/allocation_counter.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <string>

namespace exc::fw {
namespace {

using exc::hal::BusState;
using exc::hal::kJointCount;

constexpr std::int64_t kCycleNs = 1'000'000;
constexpr double kQuietNaN = std::numeric_limits<double>::quiet_NaN();

// A cycle where everything is healthy: the devices booted, all heartbeats fresh, every joint
// sampled mid-range.
SupervisorInputs healthy(std::int64_t time_ns = 0) {
  SupervisorInputs in{};
  in.time_ns = time_ns;
  in.boot.complete = true;
  for (auto& node : in.nodes) {
    node.heartbeat_seen = true;
    node.heartbeat_age_ns = 10'000'000;
    node.nmt_state = exc::hal::NmtState::Operational;
  }
  // The valves' latest status arrived a cycle ago (its mode is judged only on a fresh status,
  // which the valve-state tests supply).
  for (auto& valve : in.valves) {
    valve.status_seen = true;
    valve.status_age_cycles = 1;
  }
  const SupervisorConfig config{};
  for (std::size_t j = 0; j < kJointCount; ++j) {
    in.joints[j].sample_fresh = true;
    in.joints[j].position_rad = 0.5 * (config.joint_min_rad[j] + config.joint_max_rad[j]);
  }
  return in;
}

// Drives a supervisor on simulated 1 ms cycles.
class Harness {
 public:
  SupervisorOutput step(SupervisorInputs in) {
    in.time_ns = now_ns;
    now_ns += kCycleNs;
    last = supervisor.update(in);
    return last;
  }
  SupervisorOutput step() { return step(healthy()); }

  void to_pre_operational() { ASSERT_EQ(step().state, SupervisorState::PreOperational); }
  void to_ready() {
    to_pre_operational();
    for (std::uint32_t i = 0; i < supervisor.config().data_valid_cycles; ++i) {
      step();
    }
    ASSERT_EQ(last.state, SupervisorState::Ready);
  }
  void to_run() {
    to_ready();
    SupervisorInputs in = healthy();
    in.run_request = true;
    ASSERT_EQ(step(in).state, SupervisorState::Run);
  }

  // Applies `mutate(inputs, cycle)` for cycle = 1, 2, ... on top of healthy inputs until the
  // supervisor faults; returns that cycle (0 if it never faulted within max_cycles). Checks that
  // every cycle before it still tracks (Run) and the faulting one commands Hold.
  std::uint32_t cycles_to_fault(const std::function<void(SupervisorInputs&, std::uint32_t)>& mutate,
                                std::uint32_t max_cycles = 2000) {
    const SupervisorState before = supervisor.state();
    for (std::uint32_t cycle = 1; cycle <= max_cycles; ++cycle) {
      SupervisorInputs in = healthy();
      mutate(in, cycle);
      const SupervisorOutput out = step(in);
      if (out.state == SupervisorState::Fault) {
        EXPECT_EQ(out.command_mode, CommandMode::Hold);
        EXPECT_TRUE(out.fault_raised);
        return cycle;
      }
      EXPECT_EQ(out.state, before) << "cycle " << cycle;
    }
    return 0;
  }

  Supervisor supervisor{};
  SupervisorOutput last{};
  std::int64_t now_ns = 0;
};

class SupervisorTest : public ::testing::Test, public Harness {};

// ---------------------------------------------------------------------------------------------
// Transitions

TEST_F(SupervisorTest, StartsInBootAndHolds) {
  EXPECT_EQ(supervisor.state(), SupervisorState::Boot);
  SupervisorInputs in{};  // no heartbeat seen
  const SupervisorOutput out = step(in);
  EXPECT_EQ(out.state, SupervisorState::Boot);
  EXPECT_EQ(out.command_mode, CommandMode::Hold);
  EXPECT_EQ(out.active_faults, 0u);
  EXPECT_FALSE(out.reason.empty());
}

TEST_F(SupervisorTest, BootWaitsForEveryNodeHeartbeat) {
  for (std::size_t missing = 0; missing < kSupervisedNodeCount; ++missing) {
    Supervisor fresh{};
    SupervisorInputs in = healthy();
    in.nodes[missing].heartbeat_seen = false;
    for (int i = 0; i < 100; ++i) {
      EXPECT_EQ(fresh.update(in).state, SupervisorState::Boot) << "node " << missing;
    }
    // A node seen but with an expired heartbeat does not count either.
    in.nodes[missing].heartbeat_seen = true;
    in.nodes[missing].heartbeat_age_ns = 300'000'001;
    EXPECT_EQ(fresh.update(in).state, SupervisorState::Boot);
    in.nodes[missing].heartbeat_age_ns = 0;
    const SupervisorOutput out = fresh.update(in);
    EXPECT_EQ(out.state, SupervisorState::PreOperational);
    EXPECT_TRUE(out.nmt_start_request);
  }
}

TEST_F(SupervisorTest, NmtStartRequestedOnlyOnEntryToPreOperational) {
  EXPECT_TRUE(step().nmt_start_request);
  for (int i = 0; i < 20; ++i) {
    EXPECT_FALSE(step().nmt_start_request);
  }
}

TEST_F(SupervisorTest, PreOperationalToReadyAfterExactlyDataValidCycles) {
  to_pre_operational();
  const std::uint32_t n = supervisor.config().data_valid_cycles;
  for (std::uint32_t i = 1; i < n; ++i) {
    EXPECT_EQ(step().state, SupervisorState::PreOperational) << i;
  }
  const SupervisorOutput out = step();
  EXPECT_EQ(out.state, SupervisorState::Ready);
  EXPECT_EQ(out.command_mode, CommandMode::Hold);
}

TEST_F(SupervisorTest, PreOperationalRestartsCountOnMissedSample) {
  to_pre_operational();
  const std::uint32_t n = supervisor.config().data_valid_cycles;
  for (std::uint32_t i = 1; i < n; ++i) {
    step();
  }
  SupervisorInputs missed = healthy();
  missed.joints[2].sample_fresh = false;
  missed.joints[2].missed_cycles = 1;
  EXPECT_EQ(step(missed).state, SupervisorState::PreOperational);
  for (std::uint32_t i = 1; i < n; ++i) {
    EXPECT_EQ(step().state, SupervisorState::PreOperational) << i;
  }
  EXPECT_EQ(step().state, SupervisorState::Ready);
}

TEST_F(SupervisorTest, PreOperationalDoesNotAcceptInvalidData) {
  to_pre_operational();
  // Missing data in PreOperational is waited for, not a fault (encoders start after NMT start).
  SupervisorInputs no_data = healthy();
  for (auto& joint : no_data.joints) {
    joint.sample_fresh = false;
    joint.missed_cycles = 100;
  }
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(step(no_data).state, SupervisorState::PreOperational);
  }
  // Out-of-range, non-finite or stale data never makes the data valid.
  SupervisorInputs out_of_range = healthy();
  out_of_range.joints[0].position_rad = 1.5;
  SupervisorInputs nan_velocity = healthy();
  nan_velocity.joints[1].velocity_rad_s = kQuietNaN;
  SupervisorInputs stale = healthy();
  stale.joints[2].stale_count = 1;
  for (const SupervisorInputs& bad : {out_of_range, nan_velocity, stale}) {
    for (int i = 0; i < 50; ++i) {
      EXPECT_EQ(step(bad).state, SupervisorState::PreOperational);
    }
  }
}

TEST_F(SupervisorTest, ReadyToRunOnRunRequestEdgeOnly) {
  to_ready();
  for (int i = 0; i < 10; ++i) {
    const SupervisorOutput out = step();
    EXPECT_EQ(out.state, SupervisorState::Ready);
    EXPECT_EQ(out.command_mode, CommandMode::Hold);
  }
  SupervisorInputs run = healthy();
  run.run_request = true;
  SupervisorOutput out = step(run);
  EXPECT_EQ(out.state, SupervisorState::Run);
  EXPECT_EQ(out.command_mode, CommandMode::Track);
  out = step(run);  // held: stays in Run
  EXPECT_EQ(out.state, SupervisorState::Run);
  EXPECT_EQ(out.command_mode, CommandMode::Track);
}

TEST_F(SupervisorTest, RunRequestBeforeReadyIsIgnored) {
  SupervisorInputs run = healthy();
  run.run_request = true;
  EXPECT_EQ(step(run).state, SupervisorState::PreOperational);
  for (std::uint32_t i = 0; i < supervisor.config().data_valid_cycles + 5; ++i) {
    step(run);  // held level: no new edge
  }
  EXPECT_EQ(last.state, SupervisorState::Ready);
  step();  // released
  EXPECT_EQ(step(run).state, SupervisorState::Run);
}

TEST_F(SupervisorTest, StopFromEveryStateIsTerminalHold) {
  const std::function<void(Harness&)> drivers[] = {
      [](Harness&) {},
      [](Harness& t) { t.to_pre_operational(); },
      [](Harness& t) { t.to_ready(); },
      [](Harness& t) { t.to_run(); },
      [](Harness& t) {
        t.to_run();
        SupervisorInputs in = healthy();
        in.bus_state = BusState::BusOff;
        t.step(in);
      },
  };
  for (const auto& drive : drivers) {
    Harness t;
    drive(t);
    SupervisorInputs stop = healthy();
    stop.stop_request = true;
    SupervisorOutput out = t.step(stop);
    EXPECT_EQ(out.state, SupervisorState::Stopped);
    EXPECT_EQ(out.command_mode, CommandMode::Hold);
    // Terminal: run, reset and faults change nothing.
    SupervisorInputs later = healthy();
    later.run_request = true;
    later.reset_request = true;
    later.bus_state = BusState::Down;
    out = t.step(later);
    EXPECT_EQ(out.state, SupervisorState::Stopped);
    EXPECT_EQ(out.command_mode, CommandMode::Hold);
    EXPECT_FALSE(out.fault_raised);
  }
}

// ---------------------------------------------------------------------------------------------
// Faults: reaction (FAULT + Hold) and the bound in cycles, from RUN.

TEST_F(SupervisorTest, EncoderMissingFaultsOnExactlyCycleBoundPlusOne) {
  to_run();
  ASSERT_EQ(supervisor.config().encoder_missing_cycles_max, 5u);
  const std::uint32_t cycle = cycles_to_fault([](SupervisorInputs& in, std::uint32_t c) {
    in.joints[1].sample_fresh = false;
    in.joints[1].missed_cycles = c;
  });
  EXPECT_EQ(cycle, 6u);
  EXPECT_TRUE(has_fault(last.active_faults, Fault::EncoderMissing));
  EXPECT_EQ(supervisor.first_fault().fault, Fault::EncoderMissing);
  EXPECT_EQ(supervisor.first_fault().subject, FaultRecord::Subject::Joint);
  EXPECT_EQ(supervisor.first_fault().index, 1u);
  EXPECT_EQ(supervisor.first_fault().detail, 6u);
}

TEST_F(SupervisorTest, SingleMissedSamplesAreTolerated) {
  to_run();
  for (int i = 0; i < 200; ++i) {
    SupervisorInputs in = healthy();
    if (i % 2 == 0) {
      in.joints[0].sample_fresh = false;
      in.joints[0].missed_cycles = 1;
    }
    EXPECT_EQ(step(in).state, SupervisorState::Run);
  }
}

TEST_F(SupervisorTest, EncoderMissingAlsoFaultsInReady) {
  to_ready();
  const std::uint32_t cycle = cycles_to_fault([](SupervisorInputs& in, std::uint32_t c) {
    in.joints[2].sample_fresh = false;
    in.joints[2].missed_cycles = c;
  });
  EXPECT_EQ(cycle, 6u);
}

TEST_F(SupervisorTest, EncoderStaleFaultsBeyondBound) {
  to_run();
  ASSERT_EQ(supervisor.config().encoder_stale_count_max, 3u);
  const std::uint32_t cycle =
      cycles_to_fault([](SupervisorInputs& in, std::uint32_t c) { in.joints[0].stale_count = c; });
  EXPECT_EQ(cycle, 4u);
  EXPECT_TRUE(has_fault(last.active_faults, Fault::EncoderStale));
}

TEST_F(SupervisorTest, HeartbeatLostFaultsWhenAgeExceedsThreePeriods) {
  to_run();
  // Heartbeat period 100 ms, lost after 3 periods = 300 ms: with the age growing 1 ms per cycle
  // from 0, the fault comes on the cycle where the age first exceeds 300 ms.
  const std::uint32_t cycle = cycles_to_fault(
      [](SupervisorInputs& in, std::uint32_t c) {
        in.nodes[4].heartbeat_age_ns = static_cast<std::int64_t>(c) * kCycleNs;
      },
      400);
  EXPECT_EQ(cycle, 301u);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::HeartbeatLost);
  EXPECT_EQ(supervisor.first_fault().subject, FaultRecord::Subject::Node);
  EXPECT_EQ(supervisor.first_fault().index, 4u);
}

TEST_F(SupervisorTest, HeartbeatLostAlsoFaultsInPreOperational) {
  to_pre_operational();
  SupervisorInputs in = healthy();
  in.nodes[0].heartbeat_age_ns = 300'000'001;
  const SupervisorOutput out = step(in);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_TRUE(has_fault(out.active_faults, Fault::HeartbeatLost));
}

TEST_F(SupervisorTest, EmergencyFaultsInTheSameCycle) {
  to_run();
  const std::uint32_t cycle = cycles_to_fault([](SupervisorInputs& in, std::uint32_t c) {
    if (c == 3) {
      in.nodes[3].emergency_errors = 1;
      in.nodes[3].emergency_code = 0x2310;  // CiA 301: current, device output side
      in.nodes[3].emergency_present = true;
    }
  });
  EXPECT_EQ(cycle, 3u);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::Emergency);
  EXPECT_EQ(supervisor.first_fault().index, 3u);
  EXPECT_EQ(supervisor.first_fault().detail, 0x2310u);
}

// One EMCY error of `code` from `node` this cycle, as the executive fills the inputs from the
// bus (the "other" fields for every code but the two reports of a missing controller).
void emcy(SupervisorInputs& in, std::size_t node, std::uint16_t code, bool present = true) {
  NodeInputs& n = in.nodes[node];
  n.emergency_errors += 1;
  n.emergency_code = code;
  n.emergency_present = present;
  if (!exc::hal::reports_controller_absence(code)) {
    n.emergency_other_errors += 1;
    n.emergency_other_code = code;
    n.emergency_other_present = present;
  }
}

// A restart (systemctl restart, a program download): the valves report 8130h (the previous
// controller's heartbeat lost) and 8250h (its demands stopped) while this one boots, and clear
// them once they hear its heartbeat and its first demands, which begin after the boot. That is
// history, not a fault: BOOT and PRE_OPERATIONAL go on, READY waits for the error resets.
TEST_F(SupervisorTest, ReportsOfThePreviousControllersAbsenceAreNotFaults) {
  SupervisorInputs booting = healthy();
  booting.boot.complete = false;
  emcy(booting, 3, 0x8130);
  emcy(booting, 4, 0x8250);
  EXPECT_EQ(step(booting).state, SupervisorState::Boot);
  SupervisorInputs later = healthy();
  later.boot.complete = false;
  later.nodes[4].emergency_code = 0x8250;
  later.nodes[4].emergency_present = true;  // node 3 heard this controller's heartbeat
  for (int i = 0; i < 400; ++i) {           // a long boot: the grace counts from its end
    ASSERT_EQ(step(later).state, SupervisorState::Boot) << i;
  }
  SupervisorInputs done = healthy();  // the boot is complete; valve 4 still waits for a demand
  done.nodes[4].emergency_code = 0x8250;
  done.nodes[4].emergency_present = true;
  EXPECT_EQ(step(done).state, SupervisorState::PreOperational);
  for (std::uint32_t i = 0; i < 2 * supervisor.config().data_valid_cycles; ++i) {
    EXPECT_EQ(step(done).state, SupervisorState::PreOperational) << "READY waits: " << i;
  }
  done.nodes[4].emergency_present = false;  // the first demands arrived
  step(done);
  EXPECT_EQ(last.state, SupervisorState::Ready);
  EXPECT_EQ(last.latched_faults, 0U);
}

// Such a report that is not cleared within the grace after BOOT (heartbeat_lost_periods x
// heartbeat_period_ns, here 300 ms, counted from the end of BOOT) is the Emergency fault.
TEST_F(SupervisorTest, AnAbsenceReportThatStaysIsAFaultAfterTheGrace) {
  SupervisorInputs booting = healthy();
  booting.boot.complete = false;
  emcy(booting, 5, 0x8250);
  for (int i = 0; i < 500; ++i) {
    ASSERT_EQ(step(booting).state, SupervisorState::Boot) << i;
    booting.nodes[5].emergency_errors = 0;
  }
  SupervisorInputs done = healthy();
  done.nodes[5].emergency_code = 0x8250;
  done.nodes[5].emergency_present = true;  // never cleared
  ASSERT_EQ(step(done).state, SupervisorState::PreOperational);
  const std::int64_t grace_ns =
      static_cast<std::int64_t>(supervisor.config().heartbeat_lost_periods) *
      supervisor.config().heartbeat_period_ns;
  std::int64_t cycles = 0;
  while (step(done).state == SupervisorState::PreOperational && cycles < 10'000) {
    ++cycles;
  }
  EXPECT_EQ(last.state, SupervisorState::Fault);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::Emergency);
  EXPECT_EQ(supervisor.first_fault().index, 5U);
  EXPECT_EQ(supervisor.first_fault().detail, 0x8250U);
  EXPECT_NEAR(static_cast<double>(cycles) * kCycleNs, static_cast<double>(grace_ns),
              2.0 * kCycleNs);
}

// Any other error in BOOT is the fault at once, as in every other state.
TEST_F(SupervisorTest, AnotherEmergencyInBootFaultsAtOnce) {
  SupervisorInputs booting = healthy();
  booting.boot.complete = false;
  emcy(booting, 4, 0x2310);
  const SupervisorOutput out = step(booting);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_TRUE(has_fault(out.latched_faults, Fault::Emergency));
  EXPECT_EQ(supervisor.first_fault().index, 4U);
  EXPECT_EQ(supervisor.first_fault().detail, 0x2310U);
}

// An error that came with an absence report in the same cycle is not hidden behind it (the
// latest code is 8130h, the error 2310h), even when both are reset within the cycle.
TEST_F(SupervisorTest, AnErrorIsNotHiddenBehindAnAbsenceReport) {
  SupervisorInputs booting = healthy();
  booting.boot.complete = false;
  emcy(booting, 3, 0x2310, false);
  emcy(booting, 3, 0x8130, false);
  ASSERT_EQ(booting.nodes[3].emergency_code, 0x8130);
  EXPECT_EQ(step(booting).state, SupervisorState::Fault);
  EXPECT_EQ(supervisor.first_fault().detail, 0x2310U);
}

// In PRE_OPERATIONAL any other EMCY faults at once; so do the absence reports in READY and RUN,
// and in PRE_OPERATIONAL after a fault reset (the devices have heard this controller: no grace).
TEST_F(SupervisorTest, AnotherEmergencyInPreOperationalFaultsAtOnce) {
  to_pre_operational();
  SupervisorInputs in = healthy();
  emcy(in, 1, 0x7300);
  EXPECT_EQ(step(in).state, SupervisorState::Fault);
  EXPECT_EQ(supervisor.first_fault().detail, 0x7300U);
}

TEST_F(SupervisorTest, AbsenceReportsFaultAtOnceInRun) {
  to_run();
  SupervisorInputs in = healthy();
  emcy(in, 4, 0x8250);
  EXPECT_EQ(step(in).state, SupervisorState::Fault);
  EXPECT_EQ(supervisor.first_fault().detail, 0x8250U);
}

TEST_F(SupervisorTest, NoGraceAfterAFaultReset) {
  to_pre_operational();
  SupervisorInputs in = healthy();
  emcy(in, 1, 0x7300, false);  // a fault, its condition gone in the same cycle
  ASSERT_EQ(step(in).state, SupervisorState::Fault);
  SupervisorInputs reset = healthy();
  reset.reset_request = true;
  ASSERT_EQ(step(reset).state, SupervisorState::PreOperational);
  SupervisorInputs absence = healthy();
  emcy(absence, 3, 0x8130);
  EXPECT_EQ(step(absence).state, SupervisorState::Fault);
  EXPECT_EQ(supervisor.first_fault().detail, 0x8130U);
}

TEST_F(SupervisorTest, EmergencyErrorResetIsNotAFault) {
  to_run();
  SupervisorInputs in = healthy();
  in.nodes[0].emergency_errors = 0;  // an error reset alone: nothing present, no event
  in.nodes[0].emergency_present = false;
  EXPECT_EQ(step(in).state, SupervisorState::Run);
}

TEST_F(SupervisorTest, EmergencyStaysPresentUntilTheNodeSendsErrorReset) {
  to_run();
  SupervisorInputs emcy = healthy();
  emcy.nodes[5].emergency_errors = 1;
  emcy.nodes[5].emergency_code = 0x8110;
  emcy.nodes[5].emergency_present = true;
  ASSERT_EQ(step(emcy).state, SupervisorState::Fault);
  SupervisorInputs reset = healthy();
  reset.reset_request = true;
  reset.nodes[5].emergency_code = 0x8110;
  reset.nodes[5].emergency_present = true;  // no error reset from the node yet
  SupervisorOutput out = step(reset);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_TRUE(has_fault(out.active_faults, Fault::Emergency));
  SupervisorInputs cleared = healthy();
  cleared.nodes[5].emergency_code = 0x8110;
  cleared.nodes[5].emergency_present = false;  // the node sent its error reset
  out = step(cleared);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_EQ(out.active_faults, 0u);
  reset.nodes[5].emergency_present = false;
  out = step(reset);
  EXPECT_EQ(out.state, SupervisorState::PreOperational);
}

TEST_F(SupervisorTest, NonFiniteStateFaultsInTheSameCycle) {
  for (int which = 0; which < 4; ++which) {
    Harness t;
    t.to_run();
    const std::uint32_t cycle = t.cycles_to_fault([which](SupervisorInputs& in, std::uint32_t c) {
      if (c < 2) {
        return;
      }
      switch (which) {
        case 0:
          in.joints[0].position_rad = kQuietNaN;
          break;
        case 1:
          in.joints[1].velocity_rad_s = kQuietNaN;
          break;
        case 2:
          in.joints[2].velocity_rad_s = std::numeric_limits<double>::infinity();
          break;
        default:
          in.joints[2].position_rad = -std::numeric_limits<double>::infinity();
          break;
      }
    });
    EXPECT_EQ(cycle, 2u) << which;
    EXPECT_EQ(t.supervisor.first_fault().fault, Fault::NonFiniteState) << which;
    EXPECT_FALSE(has_fault(t.last.active_faults, Fault::JointLimit)) << which;
  }
}

TEST_F(SupervisorTest, JointLimitFaultsJustBeyondRangePlusMargin) {
  const SupervisorConfig config{};
  for (std::size_t j = 0; j < kJointCount; ++j) {
    for (const bool upper : {false, true}) {
      Harness t;
      t.to_run();
      const double edge = upper ? config.joint_max_rad[j] + config.joint_limit_margin_rad
                                : config.joint_min_rad[j] - config.joint_limit_margin_rad;
      const double step_rad = upper ? 1e-6 : -1e-6;
      // At the edge itself: no fault.
      SupervisorInputs at_edge = healthy();
      at_edge.joints[j].position_rad = edge;
      EXPECT_EQ(t.step(at_edge).state, SupervisorState::Run) << j << upper;
      SupervisorInputs beyond = healthy();
      beyond.joints[j].position_rad = edge + step_rad;
      const SupervisorOutput out = t.step(beyond);
      EXPECT_EQ(out.state, SupervisorState::Fault) << j << upper;
      EXPECT_EQ(out.command_mode, CommandMode::Hold);
      EXPECT_EQ(t.supervisor.first_fault().fault, Fault::JointLimit);
      EXPECT_EQ(t.supervisor.first_fault().index, j);
    }
  }
}

TEST_F(SupervisorTest, TrackingErrorFaultsBeyondBoundInRunOnly) {
  to_ready();
  SupervisorInputs large = healthy();
  large.joints[0].tracking_error_rad = 1.0;
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(step(large).state, SupervisorState::Ready);  // valves hold: no tracking to judge
  }
  SupervisorInputs run = healthy();
  run.run_request = true;
  ASSERT_EQ(step(run).state, SupervisorState::Run);
  const double bound = supervisor.config().tracking_error_max_rad[2];
  SupervisorInputs at_bound = healthy();
  at_bound.joints[2].tracking_error_rad = -bound;
  EXPECT_EQ(step(at_bound).state, SupervisorState::Run);
  const std::uint32_t cycle = cycles_to_fault([bound](SupervisorInputs& in, std::uint32_t) {
    in.joints[2].tracking_error_rad = -(bound + 1e-6);
  });
  EXPECT_EQ(cycle, 1u);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::TrackingError);
  EXPECT_EQ(supervisor.first_fault().index, 2u);
}

TEST_F(SupervisorTest, NaNTrackingErrorFaults) {
  to_run();
  SupervisorInputs in = healthy();
  in.joints[1].tracking_error_rad = kQuietNaN;
  EXPECT_EQ(step(in).state, SupervisorState::Fault);
}

TEST_F(SupervisorTest, PersistentSaturationFaultsAfterBoundPlusOneCycles) {
  to_run();
  ASSERT_EQ(supervisor.config().saturation_cycles_max, 500u);
  const std::uint32_t cycle = cycles_to_fault(
      [](SupervisorInputs& in, std::uint32_t) { in.joints[0].torque_saturated = true; });
  EXPECT_EQ(cycle, 501u);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::Saturation);
  EXPECT_EQ(supervisor.first_fault().detail, 501u);
}

TEST_F(SupervisorTest, InterruptedSaturationRestartsTheCount) {
  to_run();
  for (int round = 0; round < 5; ++round) {
    SupervisorInputs saturated = healthy();
    saturated.joints[1].torque_saturated = true;
    for (int i = 0; i < 500; ++i) {
      ASSERT_EQ(step(saturated).state, SupervisorState::Run);
    }
    ASSERT_EQ(step().state, SupervisorState::Run);
  }
}

TEST_F(SupervisorTest, OverrunStormFaultsBeyondBound) {
  to_run();
  ASSERT_EQ(supervisor.config().overruns_in_window_max, 10u);
  const std::uint32_t cycle =
      cycles_to_fault([](SupervisorInputs& in, std::uint32_t c) { in.overruns_in_window = c; });
  EXPECT_EQ(cycle, 11u);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::OverrunStorm);
  EXPECT_EQ(supervisor.first_fault().detail, 11u);
}

TEST_F(SupervisorTest, BusOffAndDownFaultInTheSameCycleFromEveryActiveState) {
  for (const BusState bus : {BusState::BusOff, BusState::Down}) {
    for (int start = 0; start < 4; ++start) {
      Harness t;
      if (start == 1) {
        t.to_pre_operational();
      } else if (start == 2) {
        t.to_ready();
      } else if (start == 3) {
        t.to_run();
      }
      SupervisorInputs in = start == 0 ? SupervisorInputs{} : healthy();
      in.bus_state = bus;
      const SupervisorOutput out = t.step(in);
      EXPECT_EQ(out.state, SupervisorState::Fault) << start;
      EXPECT_EQ(out.command_mode, CommandMode::Hold);
      EXPECT_TRUE(out.fault_raised);
      EXPECT_EQ(t.supervisor.first_fault().fault,
                bus == BusState::BusOff ? Fault::BusOff : Fault::BusDown);
    }
  }
}

TEST_F(SupervisorTest, ErrorWarningAndErrorPassiveAreNotFaults) {
  to_run();
  for (const BusState bus : {BusState::ErrorWarning, BusState::ErrorPassive}) {
    SupervisorInputs in = healthy();
    in.bus_state = bus;
    EXPECT_EQ(step(in).state, SupervisorState::Run);
  }
}

// ---------------------------------------------------------------------------------------------
// Latching, reset, reporting

TEST_F(SupervisorTest, FaultIsLatchedUntilResetAndCauseGone) {
  to_run();
  SupervisorInputs down = healthy();
  down.bus_state = BusState::Down;
  ASSERT_EQ(step(down).state, SupervisorState::Fault);
  // Cause gone, no reset: stays latched and holding.
  for (int i = 0; i < 100; ++i) {
    const SupervisorOutput out = step();
    EXPECT_EQ(out.state, SupervisorState::Fault);
    EXPECT_EQ(out.command_mode, CommandMode::Hold);
    EXPECT_EQ(out.active_faults, 0u);
    EXPECT_TRUE(has_fault(out.latched_faults, Fault::BusDown));
    EXPECT_FALSE(out.fault_raised);
  }
  // Reset while the cause is present: refused.
  down.reset_request = true;
  SupervisorOutput out = step(down);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_NE(out.reason.find("refused"), std::string_view::npos);
  // Reset held while the cause goes away: needs a new edge.
  SupervisorInputs held = healthy();
  held.reset_request = true;
  EXPECT_EQ(step(held).state, SupervisorState::Fault);
  step();
  out = step(held);
  EXPECT_EQ(out.state, SupervisorState::PreOperational);
  EXPECT_EQ(out.command_mode, CommandMode::Hold);
  EXPECT_TRUE(out.nmt_start_request);
  EXPECT_EQ(out.latched_faults, 0u);
  EXPECT_FALSE(supervisor.first_fault().valid);
  // After reset the data is validated again and a fresh run request is needed.
  SupervisorInputs run_held = healthy();
  run_held.run_request = true;
  for (std::uint32_t i = 0; i < supervisor.config().data_valid_cycles + 5; ++i) {
    step(run_held);
  }
  EXPECT_EQ(last.state, SupervisorState::Ready);
}

TEST_F(SupervisorTest, DataFaultsClearOnResetAndAreRevalidatedInPreOperational) {
  to_run();
  ASSERT_EQ(cycles_to_fault([](SupervisorInputs& in, std::uint32_t c) {
              in.joints[0].sample_fresh = false;
              in.joints[0].missed_cycles = c;
            }),
            6u);
  // Encoders silent (nodes left operational): reset is accepted, PreOperational waits for data.
  SupervisorInputs silent = healthy();
  for (auto& joint : silent.joints) {
    joint.sample_fresh = false;
    joint.missed_cycles = 50;
  }
  silent.reset_request = true;
  EXPECT_EQ(step(silent).state, SupervisorState::PreOperational);
  silent.reset_request = false;
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(step(silent).state, SupervisorState::PreOperational);
  }
}

TEST_F(SupervisorTest, JointLimitInFaultBlocksResetWhileFreshSamplesShowIt) {
  to_run();
  SupervisorInputs beyond = healthy();
  beyond.joints[0].position_rad = 1.0;
  ASSERT_EQ(step(beyond).state, SupervisorState::Fault);
  beyond.reset_request = true;
  EXPECT_EQ(step(beyond).state, SupervisorState::Fault);
  SupervisorInputs back = healthy();
  back.reset_request = true;
  step();
  EXPECT_EQ(step(back).state, SupervisorState::PreOperational);
}

TEST_F(SupervisorTest, HeartbeatFaultFromBootBlocksResetUntilAllNodesSeen) {
  SupervisorInputs in{};
  in.bus_state = BusState::BusOff;
  ASSERT_EQ(step(in).state, SupervisorState::Fault);
  in.bus_state = BusState::Active;
  in.reset_request = true;
  const SupervisorOutput out = step(in);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_TRUE(has_fault(out.active_faults, Fault::HeartbeatLost));
  step();
  SupervisorInputs all_seen = healthy();
  all_seen.reset_request = true;
  EXPECT_EQ(step(all_seen).state, SupervisorState::PreOperational);
}

TEST_F(SupervisorTest, FirstFaultRecordKeepsTheFirstAndReportsLaterFaults) {
  to_run();
  const std::int64_t fault_time = now_ns;
  SupervisorInputs first = healthy();
  first.joints[2].stale_count = 10;
  first.overruns_in_window = 100;  // same cycle: OverrunStorm has the lower number
  SupervisorOutput out = step(first);
  ASSERT_EQ(out.state, SupervisorState::Fault);
  EXPECT_EQ(out.raised_faults, fault_bit(Fault::OverrunStorm) | fault_bit(Fault::EncoderStale));
  EXPECT_EQ(supervisor.first_fault().fault, Fault::OverrunStorm);
  EXPECT_EQ(supervisor.first_fault().time_ns, fault_time);
  EXPECT_TRUE(supervisor.first_fault().valid);
  EXPECT_EQ(out.reason, "fault: control-cycle overrun storm");
  // A later, different fault is reported as raised but does not replace the record.
  SupervisorInputs later = healthy();
  later.bus_state = BusState::BusOff;
  out = step(later);
  EXPECT_TRUE(out.fault_raised);
  EXPECT_EQ(out.raised_faults, fault_bit(Fault::BusOff));
  EXPECT_EQ(supervisor.first_fault().fault, Fault::OverrunStorm);
  EXPECT_TRUE(has_fault(out.latched_faults, Fault::EncoderStale));
  // The same fault again is not raised again.
  out = step(later);
  EXPECT_FALSE(out.fault_raised);
  EXPECT_EQ(out.raised_faults, 0u);
}

TEST(SupervisorInvariants, HoldUnlessRunAndNoExitFromFaultWithoutReset) {
  // Random, mostly healthy cycles with occasional faults and requests; fixed seed.
  std::mt19937 random(20261212);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Supervisor supervisor{};
  SupervisorState previous = supervisor.state();
  bool previous_run = false;
  bool previous_reset = false;
  std::set<SupervisorState> visited;
  for (int cycle = 0; cycle < 200000; ++cycle) {
    SupervisorInputs in = healthy(static_cast<std::int64_t>(cycle) * kCycleNs);
    const double r = unit(random);
    if (r < 0.002) {
      in.bus_state = BusState::BusOff;
    } else if (r < 0.004) {
      in.joints[1].missed_cycles = 6;
      in.joints[1].sample_fresh = false;
    } else if (r < 0.006) {
      in.joints[0].tracking_error_rad = 0.5;
    } else if (r < 0.008) {
      in.nodes[2].heartbeat_age_ns = 400'000'000;
    }
    in.run_request = unit(random) < 0.3;
    in.reset_request = unit(random) < 0.3;
    in.stop_request = cycle > 190000 && unit(random) < 0.001;
    const SupervisorOutput out = supervisor.update(in);
    visited.insert(out.state);
    const bool run_edge = in.run_request && !previous_run;
    const bool reset_edge = in.reset_request && !previous_reset;
    ASSERT_EQ(out.command_mode == CommandMode::Track, out.state == SupervisorState::Run) << cycle;
    ASSERT_EQ(out.raised_faults & ~out.latched_faults, 0u) << cycle;
    ASSERT_EQ(out.fault_raised, out.raised_faults != 0) << cycle;
    if (out.state != SupervisorState::Stopped && out.state != SupervisorState::Fault) {
      ASSERT_EQ(out.active_faults, 0u) << cycle;
      ASSERT_EQ(out.latched_faults, 0u) << cycle;
    }
    if (previous == SupervisorState::Fault && out.state != SupervisorState::Fault &&
        out.state != SupervisorState::Stopped) {
      ASSERT_TRUE(reset_edge) << cycle;
      ASSERT_EQ(out.state, SupervisorState::PreOperational) << cycle;
    }
    if (previous != SupervisorState::Run && out.state == SupervisorState::Run) {
      ASSERT_EQ(previous, SupervisorState::Ready) << cycle;
      ASSERT_TRUE(run_edge) << cycle;
    }
    if (previous == SupervisorState::Stopped) {
      ASSERT_EQ(out.state, SupervisorState::Stopped) << cycle;
    }
    previous = out.state;
    previous_run = in.run_request;
    previous_reset = in.reset_request;
  }
  // The walk went through every state after BOOT (left on the first, healthy, cycle).
  for (const SupervisorState state :
       {SupervisorState::PreOperational, SupervisorState::Ready, SupervisorState::Run,
        SupervisorState::Fault, SupervisorState::Stopped}) {
    EXPECT_TRUE(visited.count(state) == 1) << to_string(state);
  }
}

// ---------------------------------------------------------------------------------------------
// Strings, configuration, allocation

TEST(SupervisorStrings, EveryEnumeratorHasADistinctName) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < kFaultCount; ++i) {
    const std::string_view name = to_string(static_cast<Fault>(i));
    EXPECT_NE(name, "unknown");
    names.emplace(name);
  }
  EXPECT_EQ(names.size(), kFaultCount);
  names.clear();
  for (std::uint8_t i = 0; i <= static_cast<std::uint8_t>(SupervisorState::Stopped); ++i) {
    const std::string_view name = to_string(static_cast<SupervisorState>(i));
    EXPECT_NE(name, "UNKNOWN");
    names.emplace(name);
  }
  EXPECT_EQ(names.size(), 6u);
  EXPECT_EQ(to_string(SupervisorState::PreOperational), "PRE_OPERATIONAL");
  EXPECT_EQ(to_string(CommandMode::Hold), "hold");
  EXPECT_EQ(to_string(CommandMode::Track), "track");
  EXPECT_EQ(to_string(SupervisedNode::ValveBucket), "valve_bucket");
}

TEST(SupervisorConfigCheck, DefaultsAreValidAndEveryBadFieldIsNamed) {
  EXPECT_TRUE(validate(SupervisorConfig{}).empty());
  struct Case {
    const char* field;
    std::function<void(SupervisorConfig&)> break_it;
  };
  const Case cases[] = {
      {"encoder_missing_cycles_max", [](SupervisorConfig& c) { c.encoder_missing_cycles_max = 0; }},
      {"encoder_stale_count_max", [](SupervisorConfig& c) { c.encoder_stale_count_max = 5000; }},
      {"heartbeat_period_ns", [](SupervisorConfig& c) { c.heartbeat_period_ns = 0; }},
      {"heartbeat_lost_periods", [](SupervisorConfig& c) { c.heartbeat_lost_periods = 0; }},
      {"joint_min_rad", [](SupervisorConfig& c) { c.joint_min_rad[1] = c.joint_max_rad[1]; }},
      {"joint_min_rad", [](SupervisorConfig& c) { c.joint_max_rad[0] = kQuietNaN; }},
      {"tracking_error_max_rad", [](SupervisorConfig& c) { c.tracking_error_max_rad[2] = 0.0; }},
      {"joint_limit_margin_rad", [](SupervisorConfig& c) { c.joint_limit_margin_rad = -0.1; }},
      {"saturation_cycles_max", [](SupervisorConfig& c) { c.saturation_cycles_max = 0; }},
      {"overruns_in_window_max", [](SupervisorConfig& c) { c.overruns_in_window_max = 200000; }},
      {"overrun_window_cycles", [](SupervisorConfig& c) { c.overrun_window_cycles = 0; }},
      {"data_valid_cycles", [](SupervisorConfig& c) { c.data_valid_cycles = 0; }},
      {"encoder_implausible_count_max",
       [](SupervisorConfig& c) { c.encoder_implausible_count_max = 1001; }},
      {"valve_status_missing_cycles_max",
       [](SupervisorConfig& c) { c.valve_status_missing_cycles_max = 0; }},
      {"valve_mode_settle_cycles", [](SupervisorConfig& c) { c.valve_mode_settle_cycles = 0; }},
  };
  for (const Case& c : cases) {
    SupervisorConfig config{};
    c.break_it(config);
    const std::string_view message = validate(config);
    EXPECT_NE(message.find(c.field), std::string_view::npos) << c.field << ": " << message;
  }
}

// ---- Issue 13: nodes that leave Operational, valves not in the commanded mode, EMCY pairs ----

// An EMCY error and its error reset in the same cycle: the error is an event that latches.
TEST_F(SupervisorTest, EmergencyErrorAndResetInTheSameCycleStillFaults) {
  to_run();
  SupervisorInputs in = healthy();
  in.nodes[3].emergency_errors = 1;  // 0x8250 ...
  in.nodes[3].emergency_code = 0x8250;
  in.nodes[3].emergency_present = false;  // ... and 0x0000 right behind it
  const SupervisorOutput out = step(in);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_TRUE(has_fault(out.latched_faults, Fault::Emergency));
  EXPECT_EQ(supervisor.first_fault().detail, 0x8250u);
  // The condition is gone afterwards, so a reset is accepted.
  SupervisorInputs reset = healthy();
  reset.reset_request = true;
  EXPECT_EQ(step(reset).state, SupervisorState::PreOperational);
}

TEST_F(SupervisorTest, NodeLeavingOperationalFaultsInReadyAndRun) {
  for (const exc::hal::NmtState state :
       {exc::hal::NmtState::Stopped, exc::hal::NmtState::PreOperational,
        exc::hal::NmtState::BootUp}) {
    for (const bool in_run : {false, true}) {
      Harness t;
      if (in_run) {
        t.to_run();
      } else {
        t.to_ready();
      }
      SupervisorInputs in = healthy();
      in.nodes[4].nmt_state = state;  // valve stick
      const SupervisorOutput out = t.step(in);
      EXPECT_EQ(out.state, SupervisorState::Fault) << static_cast<int>(state);
      EXPECT_EQ(out.command_mode, CommandMode::Hold);
      EXPECT_EQ(t.supervisor.first_fault().fault, Fault::NodeState);
      EXPECT_EQ(t.supervisor.first_fault().index, 4u);
      EXPECT_EQ(t.supervisor.first_fault().detail, static_cast<std::uint32_t>(state));
    }
  }
}

TEST_F(SupervisorTest, ReadyWaitsUntilEveryNodeReportsOperational) {
  to_pre_operational();
  SupervisorInputs in = healthy();
  in.nodes[1].nmt_state = exc::hal::NmtState::PreOperational;  // its post-start heartbeat is due
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(step(in).state, SupervisorState::PreOperational);  // no fault: not yet required
  }
  EXPECT_EQ(step().state, SupervisorState::Ready);
}

TEST_F(SupervisorTest, ValveNotInTheCommandedModeFaultsOnItsNextStatus) {
  to_run();
  // While the command settles after READY -> RUN a fresh status may still say Hold.
  for (std::uint32_t i = 0; i < supervisor.config().valve_mode_settle_cycles; ++i) {
    SupervisorInputs settling = healthy();
    settling.valves[0].status_age_cycles = 0;
    settling.valves[0].actual_mode = exc::hal::ValveMode::Hold;
    ASSERT_EQ(step(settling).state, SupervisorState::Run) << i;
  }
  SupervisorInputs active = healthy();
  active.valves[0].status_age_cycles = 0;
  active.valves[0].actual_mode = exc::hal::ValveMode::Active;
  ASSERT_EQ(step(active).state, SupervisorState::Run);
  // The boom valve reports Hold (it was stopped or reset behind our back).
  SupervisorInputs held = healthy();
  held.valves[0].status_age_cycles = 0;
  held.valves[0].actual_mode = exc::hal::ValveMode::Hold;
  const SupervisorOutput out = step(held);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::ValveState);
  EXPECT_EQ(supervisor.first_fault().index, 3u);  // SupervisedNode::ValveBoom
  EXPECT_EQ(supervisor.first_fault().detail & 0xFFu, kValveModeMismatch);
}

TEST_F(SupervisorTest, ValveTimeoutOrFaultBitFaults) {
  for (const bool timeout : {true, false}) {
    Harness t;
    t.to_run();
    SupervisorInputs in = healthy();
    in.valves[2].command_timeout = timeout;
    in.valves[2].device_fault = !timeout;
    EXPECT_EQ(t.step(in).state, SupervisorState::Fault);
    EXPECT_EQ(t.supervisor.first_fault().fault, Fault::ValveState);
    EXPECT_EQ(t.supervisor.first_fault().detail & 0xFFu,
              timeout ? kValveTimeoutBit : kValveFaultBit);
  }
}

TEST_F(SupervisorTest, SilentValveFaultsAfterTheStatusBound) {
  to_run();
  const std::uint32_t bound = supervisor.config().valve_status_missing_cycles_max;
  const std::uint32_t cycle = cycles_to_fault(
      [](SupervisorInputs& in, std::uint32_t c) { in.valves[1].status_age_cycles = c; });
  EXPECT_EQ(cycle, bound + 1);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::ValveState);
  EXPECT_EQ(supervisor.first_fault().detail & 0xFFu, kValveStatusMissing);
}

TEST_F(SupervisorTest, ImplausibleEncoderFaultsWhenItPersists) {
  to_run();
  const std::uint32_t bound = supervisor.config().encoder_implausible_count_max;
  const std::uint32_t cycle = cycles_to_fault(
      [](SupervisorInputs& in, std::uint32_t c) { in.joints[2].implausible_count = c; });
  EXPECT_EQ(cycle, bound + 1);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::EncoderImplausible);
  EXPECT_EQ(supervisor.first_fault().index, 2u);
}

// ---------------------------------------------------------------------------------------------
// The CiA 302 boot of the devices

TEST_F(SupervisorTest, BootWaitsForTheDevicesBootThenRequestsNmtStart) {
  SupervisorInputs in = healthy();
  in.boot.complete = false;  // every heartbeat is there, the boot is still running
  for (int i = 0; i < 200; ++i) {
    const SupervisorOutput out = step(in);
    ASSERT_EQ(out.state, SupervisorState::Boot) << i;
    EXPECT_EQ(out.command_mode, CommandMode::Hold);
    EXPECT_FALSE(out.nmt_start_request);
    EXPECT_EQ(out.active_faults, 0u);
  }
  const SupervisorOutput out = step();
  EXPECT_EQ(out.state, SupervisorState::PreOperational);
  EXPECT_TRUE(out.nmt_start_request);
}

struct BootFailureCase {
  Fault fault;
  std::uint16_t index;
  std::uint8_t subindex;
  std::uint32_t abort_code;
  std::uint32_t expected;
  std::uint32_t actual;
};

class SupervisorBootFailure : public ::testing::TestWithParam<BootFailureCase> {};

TEST_P(SupervisorBootFailure, FaultsAtOnceAndRecordsNodeObjectAndAbortCode) {
  const BootFailureCase& c = GetParam();
  Harness h;
  SupervisorInputs in = healthy();
  in.boot.complete = false;
  ASSERT_EQ(h.step(in).state, SupervisorState::Boot);
  in.boot.failed = true;
  in.boot.fault = c.fault;
  in.boot.node = static_cast<std::uint8_t>(SupervisedNode::ValveStick);
  in.boot.object_index = c.index;
  in.boot.object_subindex = c.subindex;
  in.boot.abort_code = c.abort_code;
  in.boot.expected = c.expected;
  in.boot.actual = c.actual;
  const SupervisorOutput out = h.step(in);
  EXPECT_EQ(out.state, SupervisorState::Fault);
  EXPECT_EQ(out.command_mode, CommandMode::Hold);
  EXPECT_EQ(out.raised_faults, fault_bit(c.fault));
  const FaultRecord& record = h.supervisor.first_fault();
  ASSERT_TRUE(record.valid);
  EXPECT_EQ(record.fault, c.fault);
  EXPECT_EQ(record.subject, FaultRecord::Subject::Node);
  EXPECT_EQ(record.index, static_cast<std::uint8_t>(SupervisedNode::ValveStick));
  EXPECT_EQ(record.object_index, c.index);
  EXPECT_EQ(record.object_subindex, c.subindex);
  EXPECT_EQ(record.abort_code, c.abort_code);
  EXPECT_EQ(record.detail, c.abort_code);
  EXPECT_EQ(record.expected, c.expected);
  EXPECT_EQ(record.actual, c.actual);
  EXPECT_NE(out.reason.find("boot"), std::string_view::npos) << out.reason;
  // It stays out of READY: valves at hold whatever else is healthy.
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(h.step(in).state, SupervisorState::Fault);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Kinds, SupervisorBootFailure,
    ::testing::Values(BootFailureCase{Fault::BootTimeout, 0x1000, 0, 0x05040000, 0, 0},
                      BootFailureCase{Fault::IdentityMismatch, 0x1018, 2, 0, 0x04080001,
                                      0x04080002},
                      BootFailureCase{Fault::BootSdoAbort, 0x1A00, 1, 0x06040041, 0, 0},
                      BootFailureCase{Fault::ReadbackMismatch, 0x1400, 5, 0, 10, 11}));

TEST_F(SupervisorTest, BootFailureFaultsInRunToo) {
  to_run();
  SupervisorInputs in = healthy();
  in.boot.failed = true;
  in.boot.fault = Fault::BootSdoAbort;
  EXPECT_EQ(step(in).state, SupervisorState::Fault);
  EXPECT_EQ(supervisor.first_fault().fault, Fault::BootSdoAbort);
}

TEST_F(SupervisorTest, ResetAfterAFailedBootWaitsInBootForTheRetriedBoot) {
  SupervisorInputs failed = healthy();
  failed.boot.complete = false;
  failed.boot.failed = true;
  failed.boot.fault = Fault::IdentityMismatch;
  ASSERT_EQ(step(failed).state, SupervisorState::Fault);
  // Refused while the failure is still there.
  SupervisorInputs refused = failed;
  refused.reset_request = true;
  EXPECT_EQ(step(refused).state, SupervisorState::Fault);
  step(failed);
  // The executive started the boot again: not failed, not complete yet.
  SupervisorInputs retry = healthy();
  retry.boot.complete = false;
  retry.reset_request = true;
  SupervisorOutput out = step(retry);
  EXPECT_EQ(out.state, SupervisorState::Boot);
  EXPECT_FALSE(out.nmt_start_request) << "no NMT start before the devices are configured";
  EXPECT_EQ(out.latched_faults, 0u);
  retry.reset_request = false;
  EXPECT_EQ(step(retry).state, SupervisorState::Boot);
  out = step();
  EXPECT_EQ(out.state, SupervisorState::PreOperational);
  EXPECT_TRUE(out.nmt_start_request);
}

TEST_F(SupervisorTest, PreOperationalReturnsToBootWhileADeviceIsBootedAgain) {
  to_pre_operational();
  SupervisorInputs rebooting = healthy();
  rebooting.boot.complete = false;
  SupervisorOutput out = step(rebooting);
  EXPECT_EQ(out.state, SupervisorState::Boot);
  EXPECT_EQ(out.active_faults, 0u);
  out = step();
  EXPECT_EQ(out.state, SupervisorState::PreOperational);
  EXPECT_TRUE(out.nmt_start_request) << "the network is started again after the re-boot";
}

TEST(SupervisorAllocation, UpdateNeverAllocates) {
  // Inputs prepared up front; then a run through every state and fault path.
  SupervisorInputs good = healthy();
  SupervisorInputs run = healthy();
  run.run_request = true;
  SupervisorInputs reset = healthy();
  reset.reset_request = true;
  SupervisorInputs missing = healthy();
  missing.joints[0].sample_fresh = false;
  missing.joints[0].missed_cycles = 50;
  SupervisorInputs emcy = healthy();
  emcy.nodes[2].emergency_errors = 1;
  emcy.nodes[2].emergency_code = 0x1000;
  emcy.nodes[2].emergency_present = true;
  SupervisorInputs emcy_reset = emcy;
  emcy_reset.nodes[2].emergency_errors = 0;
  emcy_reset.nodes[2].emergency_present = false;
  SupervisorInputs saturated = healthy();
  saturated.joints[1].torque_saturated = true;
  SupervisorInputs stop = healthy();
  stop.stop_request = true;
  Supervisor supervisor{};

  exc::test::AllocationGuard guard;
  std::size_t faults = 0;
  std::size_t runs = 0;
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 20; ++i) {
      supervisor.update(good);
    }
    runs += supervisor.update(run).state == SupervisorState::Run ? 1u : 0u;
    supervisor.update(good);
    const SupervisorInputs& bad = round == 0 ? missing : round == 1 ? emcy : saturated;
    for (int i = 0; i < 600; ++i) {
      faults += supervisor.update(bad).fault_raised ? 1u : 0u;
    }
    supervisor.update(emcy_reset);
    supervisor.update(good);
    supervisor.update(reset);
  }
  supervisor.update(stop);
  const std::size_t allocations = guard.allocations();
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(runs, 3u);
  EXPECT_EQ(faults, 3u);
  EXPECT_EQ(supervisor.state(), SupervisorState::Stopped);
  // The counter itself works.
  auto* probe = new int(1);
  EXPECT_GT(guard.allocations(), allocations);
  delete probe;
}

}  // namespace
}  // namespace exc::fw
