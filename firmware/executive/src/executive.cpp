#include "exc/fw/executive.hpp"

#include <bit>
#include <cmath>

#include "exc/hal/protocol.hpp"

namespace exc::fw {

namespace {

using exc::hal::kJointCount;

constexpr bool in_range(std::int64_t value, std::int64_t low, std::int64_t high) noexcept {
  return value >= low && value <= high;
}

/// NMT state the controller announces in its heartbeat for a supervisor state.
exc::hal::NmtState controller_nmt_state(SupervisorState state) noexcept {
  switch (state) {
    case SupervisorState::Boot:
    case SupervisorState::PreOperational:
    case SupervisorState::Ready:
    case SupervisorState::Fault:
      return exc::hal::NmtState::PreOperational;
    case SupervisorState::Run:
      return exc::hal::NmtState::Operational;
    case SupervisorState::Stopped:
      return exc::hal::NmtState::Stopped;
  }
  return exc::hal::NmtState::PreOperational;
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
      adaptive_(dynamic_cast<RobustAdaptiveLaw*>(&law)),
      config_(config),
      estimator_(config.estimator),
      supervisor_(config.supervisor),
      trajectory_(config.trajectory, config.trajectory.waypoints_rad.back()) {}

void Executive::begin_cycle(std::int64_t cycle_start_ns) noexcept {
  cycle_start_ns_ = cycle_start_ns;
  record_ = CycleRecord{};
  record_.cycle = cycle_;
  record_.cycle_start_ns = cycle_start_ns;
  bus_state_ = exc::hal::BusState::Active;
  note_send(bus_.send_sync());
  record_.sync_counter = bus_.sync_counter();
  if (cycle_start_ns >= next_heartbeat_ns_) {
    note_send(bus_.send_heartbeat(controller_nmt_state(supervisor_.state())));
    next_heartbeat_ns_ = cycle_start_ns + config_.heartbeat_period_ns;
  }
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

  // 1. Estimate.
  EncoderSample encoder_sample;
  bool complete = true;
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const bool usable = samples[joint].usable();
    encoder_sample.valid[joint] = usable;
    encoder_sample.counts[joint] = samples[joint].position_counts;
    record_.sample_fresh[joint] = usable;
    complete = complete && usable;
    if (usable) {
      last_measured_rad_(static_cast<Eigen::Index>(joint)) = samples[joint].position_rad();
    }
  }
  record_.complete = complete;
  if (!complete) {
    ++counters_.incomplete_cycles;
  }
  const double nominal_period_s = static_cast<double>(config_.period_ns) * 1e-9;
  double period_s = nominal_period_s;
  if (have_last_cycle_) {
    const std::int64_t delta_ns = cycle_start_ns_ - last_cycle_start_ns_;
    if (delta_ns > config_.period_ns / 2 && delta_ns < 2 * config_.period_ns) {
      period_s = static_cast<double>(delta_ns) * 1e-9;
    }
  }
  last_cycle_start_ns_ = cycle_start_ns_;
  have_last_cycle_ = true;
  const JointEstimate estimate = estimator_.update(encoder_sample, period_s);
  record_.measured_position_rad = last_measured_rad_;
  record_.state = estimate.state;

  // Stale or repeated counters: the bus counts them in total; a joint without a fresh sample in a
  // cycle where such rejects arrived is charged with one (conservative attribution).
  const exc::hal::RejectCounters& rejects = bus_.rejects();
  const std::uint64_t stale_rejects = rejects[exc::hal::RejectReason::StaleCounter] +
                                      rejects[exc::hal::RejectReason::RepeatedCounter];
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
    in.sample_fresh = encoder_sample.valid[joint];
    in.missed_cycles = estimate.consecutive_misses[joint];
    if (in.sample_fresh) {
      stale_counts_[joint] = 0;
    } else if (stale_this_cycle) {
      ++stale_counts_[joint];
    }
    in.stale_counter_count = stale_counts_[joint];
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
    const bool new_error = status.emergency_count != last_emergency_count_[node];
    const bool cleared = last_in_error_[node] && !status.in_error;
    in.emergency_received = new_error || cleared;
    in.emergency_code = status.in_error ? status.last_emergency.error_code : exc::hal::kEmcyNoError;
    last_emergency_count_[node] = status.emergency_count;
    last_in_error_[node] = status.in_error;
  }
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
  Vec3 torque = Vec3::Zero();
  if (run_now) {
    torque = law_.update(estimate.state, reference, nominal_period_s);
    const std::array<double, kJointCount> demand{torque(0), torque(1), torque(2)};
    note_send(bus_.send_torque_demands(demand, exc::hal::ValveMode::Active));
  } else if (bus_.sync_counter() != 0) {
    note_send(bus_.send_hold());
  }
  for (std::size_t joint = 0; joint < kJointCount; ++joint) {
    const auto i = static_cast<Eigen::Index>(joint);
    last_saturated_[joint] =
        run_now && !(std::abs(torque(i)) < exc::hal::kTorqueLimits_Nm[joint] * (1.0 - 1e-9));
    record_.torque_saturated[joint] = last_saturated_[joint];
  }
  record_.torque_Nm = torque;
  if (adaptive_ != nullptr) {
    record_.rho_hat_valid = true;
    record_.rho_hat = adaptive_->rho_hat();
  }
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
