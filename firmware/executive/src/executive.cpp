#include "exc/fw/executive.hpp"

#include <bit>
#include <cmath>

#include "exc/canopen/boot.hpp"
#include "exc/hal/protocol.hpp"

namespace exc::fw {

namespace {

using exc::hal::kJointCount;

constexpr bool in_range(std::int64_t value, std::int64_t low, std::int64_t high) noexcept {
  return value >= low && value <= high;
}

/// The supervisor's fault for a boot failure.
Fault boot_fault(exc::canopen::BootFailure failure) noexcept {
  switch (failure) {
    case exc::canopen::BootFailure::IdentityMismatch:
      return Fault::IdentityMismatch;
    case exc::canopen::BootFailure::SdoAbort:
      return Fault::BootSdoAbort;
    case exc::canopen::BootFailure::ReadbackMismatch:
      return Fault::ReadbackMismatch;
    case exc::canopen::BootFailure::None:
    case exc::canopen::BootFailure::Timeout:
      return Fault::BootTimeout;
  }
  return Fault::BootTimeout;
}

BootInputs boot_inputs(const exc::hal::BootStatus& status) noexcept {
  BootInputs in;
  in.complete = status.complete;
  in.failed = status.failed;
  if (status.failed) {
    in.fault = boot_fault(status.failure.failure);
    in.node = static_cast<std::uint8_t>(status.device);
    in.object_index = status.failure.object.index;
    in.object_subindex = status.failure.object.subindex;
    in.abort_code = static_cast<std::uint32_t>(status.failure.abort);
    in.expected = status.failure.expected;
    in.actual = status.failure.actual;
  }
  return in;
}

}  // namespace

std::string_view validate(const ExecutiveConfig& config) noexcept {
  if (!in_range(config.period_ns, 100'000, 100'000'000)) {
    return "executive.period_ns must be in [1e5, 1e8] ns";
  }
  if (config.encoder_deadline_offset_ns <= 0 ||
      config.encoder_deadline_offset_ns >= config.period_ns) {
    return "executive.encoder_deadline_offset_ns must be in (0, period_ns) ns";
  }
  if (!in_range(config.heartbeat_period_ns, 1'000'000, 10'000'000'000)) {
    return "executive.heartbeat_period_ns must be in [1e6, 1e10] ns";
  }
  if (config.supervisor.overrun_window_cycles > kOverrunWindowCyclesMax) {
    return "supervisor.overrun_window_cycles must be in [1, 8192] cycles for the executive";
  }
  if (const char* message = config.trajectory.validate(); message != nullptr) {
    return message;
  }
  if (const char* message = JointEstimator::validate(config.estimator); message != nullptr) {
    return message;
  }
  return exc::fw::validate(config.supervisor);
}

Executive::Executive(exc::hal::ControllerBus& bus, const exc::hal::Clock& clock, ControlLaw& law,
                     const ExecutiveConfig& config) noexcept
    : bus_(bus),
      clock_(clock),
      law_(law),
      config_(config),
      estimator_(config.estimator),
      supervisor_(config.supervisor),
      trajectory_(config.trajectory, config.trajectory.waypoints_rad.back()) {
  bus_.set_heartbeat_period(config.heartbeat_period_ns);
}

bool Executive::parameters_changeable() const noexcept {
  return !in_run_ && !run_pending_ && supervisor_.state() != SupervisorState::Run;
}

bool Executive::apply_parameters(const ExecutiveConfig& config, const ControlLaw& law) noexcept {
  if (!parameters_changeable() || config.period_ns != config_.period_ns ||
      config.encoder_deadline_offset_ns != config_.encoder_deadline_offset_ns ||
      config.heartbeat_period_ns != config_.heartbeat_period_ns) {
    return false;
  }
  if (!law_.assign(law)) {
    return false;
  }
  config_.trajectory = config.trajectory;
  config_.estimator = config.estimator;
  config_.supervisor = config.supervisor;
  estimator_.reconfigure(config.estimator);
  supervisor_.reconfigure(config.supervisor);
  trajectory_ = DiggingTrajectory(config.trajectory, config.trajectory.waypoints_rad.back());
  overrun_bits_ = {};
  overruns_in_window_ = 0;
  return true;
}

void Executive::begin_cycle(std::int64_t cycle_start_ns) noexcept {
  cycle_start_ns_ = cycle_start_ns;
  record_ = CycleRecord{};
  record_.cycle = cycle_;
  record_.cycle_start_ns = cycle_start_ns;
  bus_state_ = exc::hal::BusState::Active;
  if (!bus_.boot_status().started) {
    bus_.start_boot();  // the CiA 302 boot of the devices runs in the cycle, bounded per cycle
  }
  // The SYNC starts once the devices are configured (their 1019h must agree with its counter
  // first) and started (NMT Start, sent in the cycle before), and then runs for good: the
  // devices' PDOs and their supervision hang on it. Started first, the devices see the SYNC
  // counter from 1 on, so the valves' status TPDOs (every 10th SYNC from their SYNC start values
  // 1, 2, 3) begin at once instead of after the counter's wrap: 240 SYNCs later, 24 s at 10 Hz.
  sync_running_ = sync_running_ || (network_started_ && bus_.boot_status().complete);
  if (sync_running_) {
    note_send(bus_.send_sync());
  }
  record_.sync_counter = bus_.sync_counter();
}

void Executive::collect(std::int64_t deadline_ns) noexcept {
  // Bounded: each poll reads at most 64 frames; a simulated port returns at once when empty, a
  // real one at the deadline. 8 rounds cap a babbling bus at 512 frames per cycle.
  for (int round = 0; round < 8; ++round) {
    const exc::hal::PollResult result = bus_.poll(deadline_ns);
    counters_.frames_received += result.frames;
    counters_.frames_rejected += result.rejected;
    if (result.port_down) {
      bus_state_ = exc::hal::BusState::Down;
    }
    if (result.complete || result.port_down || result.frames == 0 ||
        clock_.now_ns() >= deadline_ns) {
      break;
    }
  }
  record_.collect_done_ns = clock_.now_ns();
}

void Executive::report_overrun() noexcept {
  overrun_this_cycle_ = true;
}

void Executive::note_send(exc::hal::SendStatus status) noexcept {
  if (status == exc::hal::SendStatus::Ok) {
    return;
  }
  ++counters_.send_failures;
  if (status == exc::hal::SendStatus::BusOff) {
    bus_state_ = exc::hal::BusState::BusOff;
  } else if (status == exc::hal::SendStatus::Down) {
    bus_state_ = exc::hal::BusState::Down;
  }
}

std::uint32_t Executive::overruns_in_window() const noexcept {
  return overruns_in_window_;
}

void Executive::record_overrun_bit(bool overrun) noexcept {
  const std::uint32_t window = config_.supervisor.overrun_window_cycles;
  const auto slot = static_cast<std::size_t>(cycle_ % window);
  std::uint64_t& block = overrun_bits_[slot / 64];
  const std::uint64_t bit = std::uint64_t{1} << (slot % 64);
  const bool old = (block & bit) != 0;
  if (old && overruns_in_window_ > 0) {
    --overruns_in_window_;
  }
  if (overrun) {
    block |= bit;
    ++overruns_in_window_;
  } else {
    block &= ~bit;
  }
}

void Executive::finish_cycle() noexcept {
  using exc::hal::Joint;
  const auto& samples = bus_.encoders();

  // 1. Estimate. A usable frame may still be refused by the estimator's plausibility gate.
  EncoderSample encoder_sample;
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    encoder_sample.valid[joint] = samples[joint].usable();
    encoder_sample.counts[joint] = samples[joint].position_counts;
    encoder_sample.timestamp_ns[joint] = samples[joint].timestamp_ns;
  }
  const double nominal_period_s = static_cast<double>(config_.period_ns) * 1e-9;
  double period_s = nominal_period_s;
  double elapsed_s = nominal_period_s;
  if (have_last_cycle_) {
    const std::int64_t delta_ns = cycle_start_ns_ - last_cycle_start_ns_;
    elapsed_s = static_cast<double>(delta_ns) * 1e-9;
    if (delta_ns > config_.period_ns / 2 && delta_ns < 2 * config_.period_ns) {
      period_s = elapsed_s;
    }
  }
  last_cycle_start_ns_ = cycle_start_ns_;
  have_last_cycle_ = true;
  const JointEstimate estimate = estimator_.update(encoder_sample, period_s, elapsed_s);
  bool complete = true;
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const bool accepted = encoder_sample.valid[joint] && !estimate.implausible[joint];
    record_.sample_fresh[joint] = accepted;
    record_.sample_implausible[joint] = estimate.implausible[joint];
    complete = complete && accepted;
    if (estimate.implausible[joint]) {
      ++counters_.encoder_implausible[joint];
    }
    if (accepted) {
      last_measured_rad_(static_cast<Eigen::Index>(joint)) = samples[joint].position_rad();
    }
  }
  record_.complete = complete;
  if (!complete) {
    ++counters_.incomplete_cycles;
  }
  record_.measured_position_rad = last_measured_rad_;
  record_.state = estimate.state;

  // Stale or repeated counters: the bus counts them in total; a joint without a fresh sample in a
  // cycle where such rejects arrived is charged with one (conservative attribution).
  const exc::hal::RejectCounters& rejects = bus_.rejects();
  const std::uint64_t stale_rejects =
      rejects[exc::hal::RejectReason::Stale] + rejects[exc::hal::RejectReason::Repeated];
  const bool stale_this_cycle = stale_rejects != last_stale_rejects_;
  last_stale_rejects_ = stale_rejects;

  // 2. Reference for the supervisor's tracking monitor: the trajectory while in RUN.
  JointReference reference;
  reference.position_rad = estimate.state.position_rad;
  if (in_run_) {
    const double t_s = static_cast<double>(cycle_start_ns_ - run_start_ns_) * 1e-9;
    const TrajectorySample sample = trajectory_.sample_with_phase(t_s);
    reference = sample.reference;
    record_.phase = sample.phase;
    record_.trajectory_time_s = t_s;
  }

  // 3. Supervise.
  SupervisorInputs inputs;
  inputs.time_ns = cycle_start_ns_;
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const auto i = static_cast<Eigen::Index>(joint);
    JointInputs& in = inputs.joints[joint];
    in.sample_fresh = record_.sample_fresh[joint];
    in.missed_cycles = estimate.consecutive_misses[joint];
    in.implausible_count = estimate.consecutive_implausible[joint];
    if (in.sample_fresh) {
      stale_counts_[joint] = 0;
    } else if (stale_this_cycle) {
      ++stale_counts_[joint];
    }
    in.stale_count = stale_counts_[joint];
    in.position_rad = estimate.state.position_rad(i);
    in.velocity_rad_s = estimate.state.velocity_rad_s(i);
    in.tracking_error_rad = reference.position_rad(i) - estimate.state.position_rad(i);
    in.torque_saturated = last_saturated_[joint];
  }
  const auto& nodes = bus_.node_status();
  for (std::size_t node = 0; node < kSupervisedNodeCount; ++node) {
    NodeInputs& in = inputs.nodes[node];
    const exc::hal::NodeStatus& status = nodes[node];
    in.heartbeat_seen = status.heard;
    in.heartbeat_age_ns = status.heard ? clock_.now_ns() - status.last_heartbeat_ns : 0;
    in.nmt_state = status.state;
    // Every EMCY error since the last cycle is an event, whatever followed it (an error reset in
    // the same poll included): the bus counts them, the difference is this cycle's.
    const std::uint64_t errors = status.emergency_count - last_emergency_count_[node];
    in.emergency_errors = errors > UINT32_MAX ? UINT32_MAX : static_cast<std::uint32_t>(errors);
    in.emergency_code = status.last_error_code;
    in.emergency_present = status.in_error;
    last_emergency_count_[node] = status.emergency_count;
    const std::uint64_t others = status.other_emergency_count - last_other_emergency_count_[node];
    in.emergency_other_errors =
        others > UINT32_MAX ? UINT32_MAX : static_cast<std::uint32_t>(others);
    in.emergency_other_code = status.last_other_error_code;
    in.emergency_other_present = status.other_error_pending;
    last_other_emergency_count_[node] = status.other_emergency_count;
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const auto j = static_cast<exc::hal::Joint>(joint);
    ValveInputs& in = inputs.valves[joint];
    const std::uint64_t count = bus_.valve_status_count(j);
    if (count != last_valve_status_count_[joint]) {
      valve_status_age_cycles_[joint] = 0;
      last_valve_status_count_[joint] = count;
    } else if (valve_status_age_cycles_[joint] < UINT32_MAX) {
      ++valve_status_age_cycles_[joint];
    }
    const exc::hal::ValveStatus& status = bus_.valve_status(j);
    in.status_seen = bus_.valve_status_received(j);
    in.status_age_cycles = valve_status_age_cycles_[joint];
    in.actual_mode = status.mode;
    in.command_timeout = status.command_timeout;
    in.device_fault = status.fault;
  }
  if (reset_pending_ && bus_.boot_status().failed) {
    bus_.start_boot();  // a reset retries the boot; the supervisor then waits for it in Boot
  }
  const exc::hal::BootStatus boot = bus_.boot_status();
  inputs.boot = boot_inputs(boot);
  record_.boot_complete = boot.complete;
  inputs.bus_state = bus_state_;
  // Compute overrun of the previous cycle (finished after its period), or reported by the loop.
  record_overrun_bit(overrun_this_cycle_);
  if (overrun_this_cycle_) {
    ++counters_.overruns;
  }
  overrun_this_cycle_ = false;
  inputs.overruns_in_window = overruns_in_window_;
  inputs.run_request = run_pending_;
  inputs.reset_request = reset_pending_;
  inputs.stop_request = stop_requested_;
  run_pending_ = false;
  reset_pending_ = false;

  const SupervisorOutput output = supervisor_.update(inputs);
  if (output.fault_raised) {
    ++counters_.faults_raised;
  }
  if (output.nmt_start_request) {
    note_send(bus_.send_nmt(exc::hal::NmtCommand::Start, exc::hal::kAllNodes));
    network_started_ = true;
    // Entering PreOperational (at boot or after a fault reset): the estimate starts again from
    // the next sample, so a joint that moved while held is not refused by the plausibility gate.
    estimator_.reset();
  }

  // 4. Entering RUN: the law starts fresh and the trajectory starts from the measured pose.
  const bool run_now = output.command_mode == CommandMode::Track;
  if (run_now && !in_run_) {
    law_.reset();
    trajectory_.restart(estimate.state.position_rad);
    run_start_ns_ = cycle_start_ns_;
    const TrajectorySample sample = trajectory_.sample_with_phase(0.0);
    reference = sample.reference;
    record_.phase = sample.phase;
    record_.trajectory_time_s = 0.0;
  }
  in_run_ = run_now;

  // 5. Control and command.
  record_.reference = reference;
  record_.tracking_error_rad = estimate.state.position_rad - reference.position_rad;
  ControlOutput output_law;
  if (run_now) {
    output_law = law_.update(estimate.state, reference, nominal_period_s);
    const Vec3& torque = output_law.torque_Nm;
    const std::array<double, kJointCount> demand{torque(0), torque(1), torque(2)};
    note_send(bus_.send_torque_demands(demand, exc::hal::ValveMode::Active));
  } else if (bus_.sync_counter() != 0) {
    note_send(bus_.send_hold());
  }
  // SDO after the cycle's PDOs: the boot's transfers (and any other client's), the manager's
  // heartbeat and EMCY.
  note_send(bus_.service());
  // Saturation as the law reports it, against its own limit (which may be below the wire's).
  last_saturated_ = output_law.saturated;
  record_.torque_saturated = output_law.saturated;
  record_.torque_Nm = output_law.torque_Nm;
  record_.law_diagnostics = output_law.diagnostics;
  record_.state_supervisor = output.state;
  record_.command_mode = output.command_mode;
  record_.active_faults = output.active_faults;
  record_.latched_faults = output.latched_faults;
  record_.finish_ns = clock_.now_ns();
  if (record_.finish_ns > cycle_start_ns_ + config_.period_ns) {
    overrun_this_cycle_ = true;  // charged to the next cycle's window slot
  }
  counters_.rejects = bus_.rejects();
  ++counters_.cycles;
  ++cycle_;
}

}  // namespace exc::fw
