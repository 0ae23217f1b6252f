#pragma once
// The executive: the firmware's per-cycle logic. Once per control period it sends SYNC (and its own
// heartbeat when due), collects the three encoder PDOs until they are complete or the encoder
// deadline passes, estimates the joint state, runs the supervisor, samples the digging trajectory,
// runs the control law and sends the valve demands (Hold unless the supervisor is in RUN).
//
// I/O only through an exc::hal::ControllerBus on a CanPort, time only through the injected
// exc::hal::Clock: the same object runs in the real-time program (excavator-fw wraps run_cycle()
// in a clock_nanosleep loop) and in the lockstep simulator (excavator-sim interleaves the three
// phases with the plant on a MemoryBus and a SimulatedClock). docs/results.md shows it closed-loop.
//
// Cycle, in order (timestamps on the injected clock):
//   begin_cycle(t0)     SYNC n; the controller heartbeat every heartbeat_period_ns
//   collect(deadline)   poll encoder PDOs answering SYNC n until all three are in or the deadline
//   finish_cycle()      estimator → supervisor → (on entering RUN: law.reset(), trajectory from the
//                       measured pose) → trajectory → law → valve PDOs; NMT Start when the
//                       supervisor asks for it
#include <array>
#include <cstdint>
#include <string_view>

#include "exc/fw/control_law.hpp"
#include "exc/fw/estimator.hpp"
#include "exc/fw/robust_adaptive.hpp"
#include "exc/fw/supervisor.hpp"
#include "exc/fw/trajectory.hpp"
#include "exc/fw/types.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/controller_bus.hpp"
#include "exc/hal/reject.hpp"

namespace exc::fw {

/// Longest overrun window the executive keeps [cycles] (validate() refuses a longer
/// supervisor.overrun_window_cycles).
inline constexpr std::uint32_t kOverrunWindowCyclesMax = 8192;

struct ExecutiveConfig {
  /// Control period [ns]. Allowed 100 µs .. 100 ms; the shipped value is 1 ms (1 kHz).
  std::int64_t period_ns = 1'000'000;
  /// Encoder receive deadline, relative to the cycle start [ns]. Allowed (0, period_ns).
  std::int64_t encoder_deadline_offset_ns = 500'000;
  /// Producer period of the controller's own heartbeat (0x701) [ns]. Allowed 1 ms .. 10 s.
  std::int64_t heartbeat_period_ns = 100'000'000;
  /// Digging-cycle reference (restarted from the measured pose when RUN begins).
  DiggingCycleConfig trajectory{};
  EstimatorConfig estimator{};
  SupervisorConfig supervisor{};
};

/// Empty when `config` is acceptable, otherwise a message naming the first bad field (its
/// trajectory, estimator and supervisor parts included). Configuration time.
[[nodiscard]] std::string_view validate(const ExecutiveConfig& config) noexcept;

/// Everything one cycle saw and did. Sign convention of the control laws: e = θ − θd.
struct CycleRecord {
  std::uint64_t cycle = 0;                    ///< index of this cycle (0 = first)
  std::int64_t cycle_start_ns = 0;            ///< as passed to begin_cycle()
  std::int64_t collect_done_ns = 0;           ///< clock when collect() returned
  std::int64_t finish_ns = 0;                 ///< clock when finish_cycle() had sent the demands
  std::uint8_t sync_counter = 0;              ///< SYNC of this cycle
  std::array<bool, 3> sample_fresh{};         ///< usable encoder sample for this SYNC, per joint
  bool complete = false;                      ///< all three samples in before the deadline
  Vec3 measured_position_rad = Vec3::Zero();  ///< encoder angle (last usable) [rad]
  JointState state{};                         ///< estimate θ, θ̂̇ used by the law
  JointReference reference{};  ///< θd, θ̇d, θ̈d (measured pose held outside RUN)
  DiggingPhase phase = DiggingPhase::Hold;
  double trajectory_time_s = 0.0;          ///< time since RUN began [s] (0 outside RUN)
  Vec3 tracking_error_rad = Vec3::Zero();  ///< e = θ − θd
  Vec3 torque_Nm = Vec3::Zero();           ///< demand sent (0 while holding)
  std::array<bool, 3> torque_saturated{};  ///< demand at its actuator limit
  bool rho_hat_valid = false;              ///< the law is a RobustAdaptiveLaw
  AdaptiveArray rho_hat{};                 ///< its ρ̂ after this cycle (zeros otherwise)
  SupervisorState state_supervisor = SupervisorState::Boot;
  CommandMode command_mode = CommandMode::Hold;
  FaultMask active_faults = 0;
  FaultMask latched_faults = 0;
};

struct ExecutiveCounters {
  std::uint64_t cycles = 0;             ///< finished cycles
  std::uint64_t incomplete_cycles = 0;  ///< cycles where some encoder sample was missing
  std::uint64_t overruns = 0;           ///< cycles finished after start + period, or reported
  std::uint64_t faults_raised = 0;      ///< cycles in which the supervisor latched a new fault
  std::uint64_t send_failures = 0;      ///< SYNC/demand/NMT/heartbeat sends not Ok
  std::uint64_t frames_received = 0;    ///< frames read by collect()
  std::uint64_t frames_rejected = 0;    ///< of which rejected by the codecs
  exc::hal::RejectCounters rejects{};   ///< the bus's reject counters, per reason
};

/// The per-cycle firmware logic. Construction and configuration allocate nothing either, but are
/// not real-time; every other method is real-time: noexcept, no allocation, bounded.
class Executive {
 public:
  /// `config` must pass validate(). `law` is not owned; it is reset when RUN begins. When it is a
  /// RobustAdaptiveLaw its ρ̂ is recorded in every CycleRecord.
  Executive(exc::hal::ControllerBus& bus, const exc::hal::Clock& clock, ControlLaw& law,
            const ExecutiveConfig& config) noexcept;

  /// Send SYNC (and the heartbeat when due); marks the start of the cycle.
  void begin_cycle(std::int64_t cycle_start_ns) noexcept;
  /// Poll encoder PDOs until this cycle's three samples are in or `deadline_ns` passes (on the
  /// bus's clock; a simulated port returns at once when nothing is queued).
  void collect(std::int64_t deadline_ns) noexcept;
  /// Estimate, supervise, track, command. Hold is sent in every state but RUN.
  void finish_cycle() noexcept;
  /// The three phases back to back with the configured encoder deadline.
  void run_cycle(std::int64_t cycle_start_ns) noexcept {
    begin_cycle(cycle_start_ns);
    collect(cycle_start_ns + config_.encoder_deadline_offset_ns);
    finish_cycle();
  }

  /// Operator requests, taken by the next finish_cycle(). Run and reset are one-shot edges (a
  /// request is presented to the supervisor for one cycle); stop is permanent (STOPPED).
  void request_run() noexcept { run_pending_ = true; }
  void request_stop() noexcept { stop_requested_ = true; }
  void request_reset() noexcept { reset_pending_ = true; }
  /// The real-time loop reports a late wake-up (counts as an overrun for the supervisor's window).
  void report_overrun() noexcept;

  [[nodiscard]] const CycleRecord& last_cycle() const noexcept { return record_; }
  [[nodiscard]] const ExecutiveCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] SupervisorState state() const noexcept { return supervisor_.state(); }
  [[nodiscard]] const Supervisor& supervisor() const noexcept { return supervisor_; }
  [[nodiscard]] const DiggingTrajectory& trajectory() const noexcept { return trajectory_; }
  [[nodiscard]] const ExecutiveConfig& config() const noexcept { return config_; }
  /// Overruns in the sliding window of config.supervisor.overrun_window_cycles cycles.
  [[nodiscard]] std::uint32_t overruns_in_window() const noexcept;

 private:
  void note_send(exc::hal::SendStatus status) noexcept;
  void record_overrun_bit(bool overrun) noexcept;

  exc::hal::ControllerBus& bus_;
  const exc::hal::Clock& clock_;
  ControlLaw& law_;
  RobustAdaptiveLaw* adaptive_ = nullptr;  // law_ as adaptive, for ρ̂ (nullptr otherwise)
  ExecutiveConfig config_;
  JointEstimator estimator_;
  Supervisor supervisor_;
  DiggingTrajectory trajectory_;

  CycleRecord record_{};
  ExecutiveCounters counters_{};
  std::uint64_t cycle_ = 0;
  std::int64_t cycle_start_ns_ = 0;
  std::int64_t last_cycle_start_ns_ = 0;
  bool have_last_cycle_ = false;
  std::int64_t next_heartbeat_ns_ = 0;
  std::int64_t run_start_ns_ = 0;
  bool in_run_ = false;
  bool run_pending_ = false;
  bool reset_pending_ = false;
  bool stop_requested_ = false;
  bool overrun_this_cycle_ = false;
  Vec3 last_measured_rad_ = Vec3::Zero();
  std::array<std::uint32_t, 3> stale_counts_{};
  std::array<bool, 3> last_saturated_{};
  exc::hal::BusState bus_state_ = exc::hal::BusState::Active;
  std::uint64_t last_stale_rejects_ = 0;
  std::array<std::uint64_t, exc::hal::ControllerBus::kRemoteNodeCount> last_emergency_count_{};
  std::array<bool, exc::hal::ControllerBus::kRemoteNodeCount> last_in_error_{};
  // Overrun window: one bit per cycle in a ring of 64-bit blocks.
  std::array<std::uint64_t, kOverrunWindowCyclesMax / 64> overrun_bits_{};
  std::uint32_t overruns_in_window_ = 0;
};

}  // namespace exc::fw
