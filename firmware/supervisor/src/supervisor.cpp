#include "exc/fw/supervisor.hpp"

#include <cmath>
#include <cstdlib>

#include "exc/machine/machine.hpp"

namespace exc::fw {
namespace {

using exc::hal::BusState;
using exc::hal::kJointCount;

// Which monitors run in which state. Data faults (encoder missing/stale, tracking, saturation) are
// not evaluated in Fault: a reset returns to PreOperational, which re-validates the data before
// Ready. Evaluating them in Fault would deadlock recovery, because CANopen encoders stop sending
// PDOs until the NMT start that PreOperational sends.
constexpr FaultMask kBoot = fault_bit(Fault::BootTimeout) | fault_bit(Fault::IdentityMismatch) |
                            fault_bit(Fault::BootSdoAbort) | fault_bit(Fault::ReadbackMismatch);
constexpr FaultMask kAlways = fault_bit(Fault::BusOff) | fault_bit(Fault::BusDown) |
                              fault_bit(Fault::Emergency) | fault_bit(Fault::OverrunStorm) | kBoot;
constexpr FaultMask kNodes = kAlways | fault_bit(Fault::HeartbeatLost);
// READY and RUN: the devices must be Operational and the valves in the commanded mode.
constexpr FaultMask kData = kNodes | fault_bit(Fault::NonFiniteState) |
                            fault_bit(Fault::JointLimit) | fault_bit(Fault::EncoderMissing) |
                            fault_bit(Fault::EncoderStale) | fault_bit(Fault::EncoderImplausible) |
                            fault_bit(Fault::NodeState) | fault_bit(Fault::ValveState);
constexpr FaultMask kControl =
    kData | fault_bit(Fault::TrackingError) | fault_bit(Fault::Saturation);
// In Fault, non-finite and limit conditions are judged on fresh samples only (see evaluate()).
constexpr FaultMask kInFault =
    kNodes | fault_bit(Fault::NonFiniteState) | fault_bit(Fault::JointLimit);

// A device's two reports of a missing controller, 8130h and 8250h
// (exc::hal::reports_controller_absence()), are what every valve sends when a firmware stops
// (systemctl restart, a program download); the next firmware clears them with its heartbeat and
// its first demands, which begin once the boot is complete. They alone are tolerated in BOOT
// and early in PRE_OPERATIONAL (absence_grace_open()); READY waits until no node reports an
// error. Every other EMCY faults at once in every state but STOPPED.
constexpr FaultMask monitors(SupervisorState state) noexcept {
  switch (state) {
    case SupervisorState::Boot:
      return kAlways;
    case SupervisorState::PreOperational:
      return kNodes;
    case SupervisorState::Ready:
      return kData;
    case SupervisorState::Run:
      return kControl;
    case SupervisorState::Fault:
      return kInFault;
    case SupervisorState::Stopped:
      return 0;
  }
  return 0;
}

constexpr std::string_view fault_reason(Fault fault) noexcept {
  switch (fault) {
    case Fault::BusOff:
      return "fault: CAN controller bus-off";
    case Fault::BusDown:
      return "fault: CAN interface down";
    case Fault::HeartbeatLost:
      return "fault: node heartbeat lost";
    case Fault::Emergency:
      return "fault: node sent EMCY";
    case Fault::OverrunStorm:
      return "fault: control-cycle overrun storm";
    case Fault::NonFiniteState:
      return "fault: non-finite joint state";
    case Fault::JointLimit:
      return "fault: joint beyond its range";
    case Fault::EncoderMissing:
      return "fault: encoder data missing";
    case Fault::EncoderStale:
      return "fault: encoder counter stale or repeated";
    case Fault::TrackingError:
      return "fault: tracking error beyond bound";
    case Fault::Saturation:
      return "fault: persistent torque saturation";
    case Fault::NodeState:
      return "fault: a node left Operational";
    case Fault::ValveState:
      return "fault: a valve is not in the commanded mode (or reports timeout/fault, or is silent)";
    case Fault::EncoderImplausible:
      return "fault: encoder samples jump further than the joint can move";
    case Fault::BootTimeout:
      return "fault: boot: a device did not answer";
    case Fault::IdentityMismatch:
      return "fault: boot: a device's identity (1000h/1018h) is not the configured one";
    case Fault::BootSdoAbort:
      return "fault: boot: a device refused its configuration (SDO abort)";
    case Fault::ReadbackMismatch:
      return "fault: boot: a configured object reads back different";
  }
  return "fault";
}

bool within_range(const SupervisorConfig& config, std::size_t joint, double position_rad) noexcept {
  return position_rad >= config.joint_min_rad[joint] - config.joint_limit_margin_rad &&
         position_rad <= config.joint_max_rad[joint] + config.joint_limit_margin_rad;
}

bool finite(const JointInputs& joint) noexcept {
  return std::isfinite(joint.position_rad) && std::isfinite(joint.velocity_rad_s);
}

// Sets `fault` in `mask` and, when it is the first condition of this evaluation, fills `record`.
// Faults are evaluated in enum order, so the lowest-numbered condition becomes the record.
void note(FaultMask& mask, FaultRecord& record, Fault fault, std::int64_t time_ns,
          FaultRecord::Subject subject, std::size_t index, std::uint32_t detail) noexcept {
  mask |= fault_bit(fault);
  if (!record.valid) {
    record.valid = true;
    record.fault = fault;
    record.time_ns = time_ns;
    record.subject = subject;
    record.index = static_cast<std::uint8_t>(index);
    record.detail = detail;
  }
}

template <typename T>
bool in_range(T value, T low, T high) noexcept {
  return value >= low && value <= high;
}

}  // namespace

std::string_view validate(const SupervisorConfig& config) noexcept {
  if (!in_range<std::uint32_t>(config.encoder_missing_cycles_max, 1, 1000)) {
    return "supervisor.encoder_missing_cycles_max must be in [1, 1000] cycles";
  }
  if (config.encoder_stale_count_max > 1000) {
    return "supervisor.encoder_stale_count_max must be in [0, 1000] samples";
  }
  if (!in_range<std::int64_t>(config.heartbeat_period_ns, 1'000'000, 10'000'000'000)) {
    return "supervisor.heartbeat_period_ns must be in [1e6, 1e10] ns";
  }
  if (!in_range<std::uint32_t>(config.heartbeat_lost_periods, 1, 100)) {
    return "supervisor.heartbeat_lost_periods must be in [1, 100] periods";
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const double low = config.joint_min_rad[joint];
    const double high = config.joint_max_rad[joint];
    if (!std::isfinite(low) || !std::isfinite(high) || !(low < high) ||
        low < -2.0 * exc::machine::kPi || high > 2.0 * exc::machine::kPi) {
      return "supervisor.joint_min_rad/joint_max_rad must be finite, min < max, within [-2pi, 2pi]";
    }
    const double tracking = config.tracking_error_max_rad[joint];
    if (!std::isfinite(tracking) || !(tracking > 0.0) || tracking > 3.2) {
      return "supervisor.tracking_error_max_rad must be in (0, 3.2] rad";
    }
  }
  if (!std::isfinite(config.joint_limit_margin_rad) || !(config.joint_limit_margin_rad >= 0.0) ||
      config.joint_limit_margin_rad > 0.5) {
    return "supervisor.joint_limit_margin_rad must be in [0, 0.5] rad";
  }
  if (!in_range<std::uint32_t>(config.saturation_cycles_max, 1, 100'000)) {
    return "supervisor.saturation_cycles_max must be in [1, 100000] cycles";
  }
  if (config.overruns_in_window_max > 100'000) {
    return "supervisor.overruns_in_window_max must be in [0, 100000] overruns";
  }
  if (!in_range<std::uint32_t>(config.overrun_window_cycles, 1, 100'000)) {
    return "supervisor.overrun_window_cycles must be in [1, 100000] cycles";
  }
  if (!in_range<std::uint32_t>(config.data_valid_cycles, 1, 100'000)) {
    return "supervisor.data_valid_cycles must be in [1, 100000] cycles";
  }
  if (config.encoder_implausible_count_max > 1000) {
    return "supervisor.encoder_implausible_count_max must be in [0, 1000] samples";
  }
  if (!in_range<std::uint32_t>(config.valve_status_missing_cycles_max, 1, 100'000)) {
    return "supervisor.valve_status_missing_cycles_max must be in [1, 100000] cycles";
  }
  if (!in_range<std::uint32_t>(config.valve_mode_settle_cycles, 1, 1000)) {
    return "supervisor.valve_mode_settle_cycles must be in [1, 1000] cycles";
  }
  return {};
}

Supervisor::Supervisor(const SupervisorConfig& config) noexcept : config_(config) {}

void Supervisor::update_emergencies(const SupervisorInputs& inputs) noexcept {
  for (std::size_t node = 0; node < kSupervisedNodeCount; ++node) {
    const NodeInputs& in = inputs.nodes[node];
    // Every EMCY error of this cycle is an event: the condition counts as present for this
    // evaluation even when an error reset (CiA 301 code 0x0000) followed it in the same cycle,
    // so the fault latches. From the next cycle on, the node's own report decides.
    emergency_active_[node] = in.emergency_errors != 0 || in.emergency_present;
    if (emergency_active_[node]) {
      emergency_code_[node] = in.emergency_code;
    }
    other_emergency_active_[node] = in.emergency_other_errors != 0 || in.emergency_other_present;
    if (other_emergency_active_[node]) {
      other_emergency_code_[node] = in.emergency_other_code;
    }
  }
}

std::uint32_t Supervisor::valve_condition(const ValveInputs& valve) const noexcept {
  if (!valve.status_seen || valve.status_age_cycles > config_.valve_status_missing_cycles_max) {
    return kValveStatusMissing;
  }
  std::uint32_t detail = 0;
  if (valve.device_fault) {
    detail |= kValveFaultBit;
  }
  if (valve.command_timeout) {
    detail |= kValveTimeoutBit;
  }
  // The mode is judged on a status that arrived this cycle, once the command has settled: the
  // valve takes the new mode with the first demand and reports it on the next SYNC.
  const exc::hal::ValveMode commanded = previous_command_ == CommandMode::Track
                                            ? exc::hal::ValveMode::Active
                                            : exc::hal::ValveMode::Hold;
  if (valve.status_age_cycles == 0 && valve.actual_mode != commanded &&
      cycles_since_command_change_ >= config_.valve_mode_settle_cycles) {
    detail |= kValveModeMismatch;
  }
  return detail == 0 ? 0 : detail | (static_cast<std::uint32_t>(valve.actual_mode) << 8);
}

bool Supervisor::nodes_operational(const SupervisorInputs& inputs) const noexcept {
  for (const NodeInputs& node : inputs.nodes) {
    if (!node.heartbeat_seen || node.nmt_state != exc::hal::NmtState::Operational) {
      return false;
    }
  }
  for (const ValveInputs& valve : inputs.valves) {
    if (valve_condition(valve) != 0) {
      return false;
    }
  }
  return true;
}

void Supervisor::update_saturation(const SupervisorInputs& inputs) noexcept {
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    if (state_ == SupervisorState::Run && inputs.joints[joint].torque_saturated) {
      if (saturated_cycles_[joint] < UINT32_MAX) {
        ++saturated_cycles_[joint];
      }
    } else {
      saturated_cycles_[joint] = 0;
    }
  }
}

bool Supervisor::absence_grace_open(std::int64_t t_ns) const noexcept {
  if (!absence_grace_armed_) {
    return false;
  }
  const std::int64_t grace_ns =
      static_cast<std::int64_t>(config_.heartbeat_lost_periods) * config_.heartbeat_period_ns;
  return t_ns - pre_operational_since_ns_ <= grace_ns ||
         pre_operational_cycles_ < 2U * config_.data_valid_cycles;
}

bool Supervisor::any_emergency_present(const SupervisorInputs& inputs) noexcept {
  for (const NodeInputs& node : inputs.nodes) {
    if (node.emergency_present) {
      return true;
    }
  }
  return false;
}

bool Supervisor::devices_up(const SupervisorInputs& inputs) const noexcept {
  bool all_seen = inputs.boot.complete;
  for (const NodeInputs& node : inputs.nodes) {
    all_seen = all_seen && node.heartbeat_seen &&
               node.heartbeat_age_ns <= static_cast<std::int64_t>(config_.heartbeat_lost_periods) *
                                            config_.heartbeat_period_ns;
  }
  return all_seen;
}

FaultMask Supervisor::evaluate(const SupervisorInputs& inputs, FaultRecord& first) noexcept {
  const FaultMask enabled = monitors(state_);
  const std::int64_t t = inputs.time_ns;
  FaultMask mask = 0;
  using Subject = FaultRecord::Subject;

  if (has_fault(enabled, Fault::BusOff) && inputs.bus_state == BusState::BusOff) {
    note(mask, first, Fault::BusOff, t, Subject::None, 0,
         static_cast<std::uint32_t>(inputs.bus_state));
  }
  if (has_fault(enabled, Fault::BusDown) && inputs.bus_state == BusState::Down) {
    note(mask, first, Fault::BusDown, t, Subject::None, 0,
         static_cast<std::uint32_t>(inputs.bus_state));
  }
  if (const BootInputs& boot = inputs.boot;
      boot.failed && has_fault(enabled, boot.fault) && (kBoot & fault_bit(boot.fault)) != 0) {
    const bool record = !first.valid;
    note(mask, first, boot.fault, t, Subject::Node, boot.node, boot.abort_code);
    if (record) {
      first.object_index = boot.object_index;
      first.object_subindex = boot.object_subindex;
      first.abort_code = boot.abort_code;
      first.expected = boot.expected;
      first.actual = boot.actual;
    }
  }
  if (has_fault(enabled, Fault::HeartbeatLost)) {
    const std::int64_t timeout_ns =
        static_cast<std::int64_t>(config_.heartbeat_lost_periods) * config_.heartbeat_period_ns;
    for (std::size_t node = 0; node < kSupervisedNodeCount; ++node) {
      const NodeInputs& in = inputs.nodes[node];
      if (!in.heartbeat_seen || in.heartbeat_age_ns > timeout_ns) {
        note(mask, first, Fault::HeartbeatLost, t, Subject::Node, node, 0);
      }
    }
  }
  if (has_fault(enabled, Fault::Emergency)) {
    const bool tolerate_absence =
        state_ == SupervisorState::Boot ||
        (state_ == SupervisorState::PreOperational && absence_grace_open(t));
    for (std::size_t node = 0; node < kSupervisedNodeCount; ++node) {
      if (other_emergency_active_[node]) {
        note(mask, first, Fault::Emergency, t, Subject::Node, node, other_emergency_code_[node]);
      } else if (emergency_active_[node] && !tolerate_absence) {
        note(mask, first, Fault::Emergency, t, Subject::Node, node, emergency_code_[node]);
      }
    }
  }
  if (has_fault(enabled, Fault::NodeState)) {
    for (std::size_t node = 0; node < kSupervisedNodeCount; ++node) {
      const NodeInputs& in = inputs.nodes[node];
      if (in.heartbeat_seen && in.nmt_state != exc::hal::NmtState::Operational) {
        note(mask, first, Fault::NodeState, t, Subject::Node, node,
             static_cast<std::uint32_t>(in.nmt_state));
      }
    }
  }
  if (has_fault(enabled, Fault::ValveState)) {
    for (std::size_t joint = 0; joint < kJointCount; ++joint) {
      if (const std::uint32_t detail = valve_condition(inputs.valves[joint]); detail != 0) {
        note(mask, first, Fault::ValveState, t, Subject::Node, kJointCount + joint, detail);
      }
    }
  }
  if (has_fault(enabled, Fault::OverrunStorm) &&
      inputs.overruns_in_window > config_.overruns_in_window_max) {
    note(mask, first, Fault::OverrunStorm, t, Subject::None, 0, inputs.overruns_in_window);
  }

  // In Fault the joint values are only judged on fresh samples; elsewhere on every cycle (the
  // executive's predicted values must be sane too).
  const bool fresh_only = state_ == SupervisorState::Fault;
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const JointInputs& in = inputs.joints[joint];
    if (fresh_only && !in.sample_fresh) {
      continue;
    }
    if (has_fault(enabled, Fault::NonFiniteState) && !finite(in)) {
      note(mask, first, Fault::NonFiniteState, t, Subject::Joint, joint, 0);
    }
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const JointInputs& in = inputs.joints[joint];
    if (fresh_only && !in.sample_fresh) {
      continue;
    }
    // NaN fails both comparisons of within_range(); report it as non-finite only.
    if (has_fault(enabled, Fault::JointLimit) && std::isfinite(in.position_rad) &&
        !within_range(config_, joint, in.position_rad)) {
      note(mask, first, Fault::JointLimit, t, Subject::Joint, joint, 0);
    }
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const JointInputs& in = inputs.joints[joint];
    if (has_fault(enabled, Fault::EncoderMissing) &&
        in.missed_cycles > config_.encoder_missing_cycles_max) {
      note(mask, first, Fault::EncoderMissing, t, Subject::Joint, joint, in.missed_cycles);
    }
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const JointInputs& in = inputs.joints[joint];
    if (has_fault(enabled, Fault::EncoderStale) &&
        in.stale_count > config_.encoder_stale_count_max) {
      note(mask, first, Fault::EncoderStale, t, Subject::Joint, joint, in.stale_count);
    }
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const JointInputs& in = inputs.joints[joint];
    if (has_fault(enabled, Fault::EncoderImplausible) &&
        in.implausible_count > config_.encoder_implausible_count_max) {
      note(mask, first, Fault::EncoderImplausible, t, Subject::Joint, joint, in.implausible_count);
    }
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const JointInputs& in = inputs.joints[joint];
    // !(|e| <= bound) so that a NaN tracking error faults as well.
    if (has_fault(enabled, Fault::TrackingError) &&
        !(std::abs(in.tracking_error_rad) <= config_.tracking_error_max_rad[joint])) {
      note(mask, first, Fault::TrackingError, t, Subject::Joint, joint, 0);
    }
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    if (has_fault(enabled, Fault::Saturation) &&
        saturated_cycles_[joint] > config_.saturation_cycles_max) {
      note(mask, first, Fault::Saturation, t, Subject::Joint, joint, saturated_cycles_[joint]);
    }
  }
  return mask;
}

SupervisorOutput Supervisor::update(const SupervisorInputs& inputs) noexcept {
  SupervisorOutput out{};
  const bool run_edge = inputs.run_request && !previous_run_request_;
  const bool reset_edge = inputs.reset_request && !previous_reset_request_;
  previous_run_request_ = inputs.run_request;
  previous_reset_request_ = inputs.reset_request;

  if (inputs.stop_request) {
    state_ = SupervisorState::Stopped;
  }

  if (state_ != SupervisorState::Stopped) {
    update_emergencies(inputs);
    update_saturation(inputs);
    FaultRecord first{};
    const FaultMask conditions = evaluate(inputs, first);
    out.active_faults = conditions;

    if (state_ != SupervisorState::Fault && conditions != 0) {
      state_ = SupervisorState::Fault;
    }

    if (state_ == SupervisorState::Fault) {
      out.raised_faults = conditions & ~latched_;
      latched_ |= conditions;
      if (!first_fault_.valid && first.valid) {
        first_fault_ = first;
      }
      if (reset_edge && conditions == 0) {
        latched_ = 0;
        first_fault_ = FaultRecord{};
        valid_cycles_ = 0;
        saturated_cycles_ = {};
        if (inputs.boot.complete) {
          state_ = SupervisorState::PreOperational;
          absence_grace_armed_ = false;  // the devices have heard this controller: no grace
          out.nmt_start_request = true;
          out.reason = "pre-operational: fault reset, waiting for valid encoder data";
        } else {
          state_ = SupervisorState::Boot;  // the devices are (being) booted again first
          out.reason = "boot: fault reset, waiting for the devices' boot";
        }
      } else if (reset_edge) {
        out.reason = "fault: reset refused, a fault condition is still present";
      }
    } else {
      switch (state_) {
        case SupervisorState::Boot: {
          if (devices_up(inputs)) {
            state_ = SupervisorState::PreOperational;
            pre_operational_since_ns_ = inputs.time_ns;
            pre_operational_cycles_ = 0;
            absence_grace_armed_ = true;
            valid_cycles_ = 0;
            out.nmt_start_request = true;
          }
          break;
        }
        case SupervisorState::PreOperational: {
          if (pre_operational_cycles_ < UINT32_MAX) {
            ++pre_operational_cycles_;
          }
          if (!inputs.boot.complete) {
            // A device was reset and is booted again: wait for it, then start the network anew.
            state_ = SupervisorState::Boot;
            out.reason = "boot: a device is booted again";
            break;
          }
          // Ready needs every node Operational by its heartbeat and every valve at Hold by its
          // status (nodes_operational), besides valid encoder data.
          bool all_valid = true;
          for (std::size_t joint = 0; joint < kJointCount; ++joint) {
            const JointInputs& in = inputs.joints[joint];
            all_valid = all_valid && in.sample_fresh && in.stale_count == 0 && finite(in) &&
                        within_range(config_, joint, in.position_rad);
          }
          valid_cycles_ = all_valid ? valid_cycles_ + 1 : 0;
          if (valid_cycles_ >= config_.data_valid_cycles) {
            if (nodes_operational(inputs) && !any_emergency_present(inputs)) {
              state_ = SupervisorState::Ready;
            } else {
              out.reason =
                  "pre-operational: waiting for every node to report Operational and no "
                  "error, and every valve Hold";
            }
          }
          break;
        }
        case SupervisorState::Ready:
          if (run_edge) {
            state_ = SupervisorState::Run;
          }
          break;
        case SupervisorState::Run:
        case SupervisorState::Fault:
        case SupervisorState::Stopped:
          break;
      }
    }
  }

  out.state = state_;
  out.latched_faults = latched_;
  out.fault_raised = out.raised_faults != 0;
  out.command_mode = state_ == SupervisorState::Run ? CommandMode::Track : CommandMode::Hold;
  if (out.command_mode != previous_command_) {
    cycles_since_command_change_ = 0;
  } else if (cycles_since_command_change_ < UINT32_MAX) {
    ++cycles_since_command_change_;
  }
  previous_command_ = out.command_mode;
  if (out.reason.empty()) {
    switch (state_) {
      case SupervisorState::Boot:
        out.reason =
            "boot: waiting for every device's boot (identity, configuration) and heartbeat";
        break;
      case SupervisorState::PreOperational:
        out.reason = "pre-operational: waiting for valid encoder data";
        break;
      case SupervisorState::Ready:
        out.reason = "ready: valves at hold, waiting for run request";
        break;
      case SupervisorState::Run:
        out.reason = "run: tracking";
        break;
      case SupervisorState::Fault:
        out.reason = first_fault_.valid ? fault_reason(first_fault_.fault) : "fault";
        break;
      case SupervisorState::Stopped:
        out.reason = "stopped: clean stop requested, valves at hold";
        break;
    }
  }
  return out;
}

std::string_view to_string(SupervisorState state) noexcept {
  switch (state) {
    case SupervisorState::Boot:
      return "BOOT";
    case SupervisorState::PreOperational:
      return "PRE_OPERATIONAL";
    case SupervisorState::Ready:
      return "READY";
    case SupervisorState::Run:
      return "RUN";
    case SupervisorState::Fault:
      return "FAULT";
    case SupervisorState::Stopped:
      return "STOPPED";
  }
  return "UNKNOWN";
}

std::string_view to_string(CommandMode mode) noexcept {
  switch (mode) {
    case CommandMode::Hold:
      return "hold";
    case CommandMode::Track:
      return "track";
  }
  return "unknown";
}

std::string_view to_string(Fault fault) noexcept {
  switch (fault) {
    case Fault::BusOff:
      return "bus_off";
    case Fault::BusDown:
      return "bus_down";
    case Fault::HeartbeatLost:
      return "heartbeat_lost";
    case Fault::Emergency:
      return "emergency";
    case Fault::OverrunStorm:
      return "overrun_storm";
    case Fault::NonFiniteState:
      return "non_finite_state";
    case Fault::JointLimit:
      return "joint_limit";
    case Fault::EncoderMissing:
      return "encoder_missing";
    case Fault::EncoderStale:
      return "encoder_stale";
    case Fault::TrackingError:
      return "tracking_error";
    case Fault::Saturation:
      return "saturation";
    case Fault::NodeState:
      return "node_state";
    case Fault::ValveState:
      return "valve_state";
    case Fault::EncoderImplausible:
      return "encoder_implausible";
    case Fault::BootTimeout:
      return "boot_timeout";
    case Fault::IdentityMismatch:
      return "identity_mismatch";
    case Fault::BootSdoAbort:
      return "boot_sdo_abort";
    case Fault::ReadbackMismatch:
      return "readback_mismatch";
  }
  return "unknown";
}

std::string_view to_string(SupervisedNode node) noexcept {
  switch (node) {
    case SupervisedNode::EncoderBoom:
      return "encoder_boom";
    case SupervisedNode::EncoderStick:
      return "encoder_stick";
    case SupervisedNode::EncoderBucket:
      return "encoder_bucket";
    case SupervisedNode::ValveBoom:
      return "valve_boom";
    case SupervisedNode::ValveStick:
      return "valve_stick";
    case SupervisedNode::ValveBucket:
      return "valve_bucket";
  }
  return "unknown";
}

}  // namespace exc::fw
