#pragma once
// The executive: the firmware's per-cycle logic. Once per control period it sends SYNC, collects
// the three encoder PDOs until they are complete or the encoder deadline passes, estimates the
// joint state, runs the supervisor, samples the digging trajectory, runs the control law, sends
// the valve demands (Hold unless the supervisor is in RUN) and then the cycle's SDO traffic: the
// CiA 302 boot of the devices runs inside the cycle from the first one, bounded per cycle
// (ControllerBus::service()), and the SYNC starts when it is complete.
//
// I/O only through an exc::hal::ControllerBus on a CanPort, time only through the injected
// exc::hal::Clock: the same object runs in the real-time program (excavator-fw wraps run_cycle()
// in a clock_nanosleep loop) and in the lockstep simulator (excavator-sim interleaves the three
// phases with the plant on a MemoryBus and a SimulatedClock). docs/results.md shows it closed-loop.
//
// Cycle, in order (timestamps on the injected clock):
//   begin_cycle(t0)     (first cycle: start the boot) SYNC n once the boot is complete
//   collect(deadline)   poll encoder PDOs in SYNC n's window until all three are in or the
//                       deadline; SDO responses, heartbeats, EMCY on the way
//   finish_cycle()      estimator → supervisor (with the boot's status) → (on entering RUN:
//                       law.reset(), trajectory from the measured pose) → trajectory → law → valve
//                       PDOs → SDO (boot) and the manager's heartbeat; NMT Start when the
//                       supervisor asks for it (the boot complete); a reset request after a failed
//                       boot starts the boot again
#include <array>
#include <cstdint>
#include <string_view>

#include "exc/fw/control_law.hpp"
#include "exc/fw/estimator.hpp"
#include "exc/fw/supervisor.hpp"
#include "exc/fw/trajectory.hpp"
#include "exc/fw/types.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/controller_bus.hpp"
#include "exc/hal/reject.hpp"

namespace exc::fw {

// The executive fills the supervisor's node inputs from the bus's node table, index by index.
static_assert(kSupervisedNodeCount == exc::hal::ControllerBus::kRemoteNodeCount);
static_assert(kSupervisedNodeCount == exc::machine::kDeviceNodeCount);

/// Longest overrun window the executive keeps [cycles] (validate() refuses a longer
/// supervisor.overrun_window_cycles).
inline constexpr std::uint32_t kOverrunWindowCyclesMax = 8192;

struct ExecutiveConfig {
  /// Control period [ns]. Allowed 100 µs .. 100 ms; the shipped value is 1 ms (1 kHz).
  std::int64_t period_ns = 1'000'000;
  /// Encoder receive deadline, relative to the cycle start [ns]. Allowed (0, period_ns).
  std::int64_t encoder_deadline_offset_ns = 500'000;
  /// Producer period of the controller's own heartbeat (0x701, the manager's 1017h) [ns], rounded
  /// to ms. Allowed 1 ms .. 10 s.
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
  std::array<bool, 3> sample_implausible{};   ///< usable frame refused by the plausibility gate
  bool complete = false;                      ///< all three samples in before the deadline
  Vec3 measured_position_rad = Vec3::Zero();  ///< encoder angle (last usable) [rad]
  JointState state{};                         ///< estimate θ, θ̂̇ used by the law
  JointReference reference{};  ///< θd, θ̇d, θ̈d (measured pose held outside RUN)
  DiggingPhase phase = DiggingPhase::Hold;
  double trajectory_time_s = 0.0;          ///< time since RUN began [s] (0 outside RUN)
  Vec3 tracking_error_rad = Vec3::Zero();  ///< e = θ − θd
  Vec3 torque_Nm = Vec3::Zero();           ///< demand sent (0 while holding)
  std::array<bool, 3> torque_saturated{};  ///< the law clipped the demand at its own limit
  LawDiagnostics law_diagnostics{};        ///< the law's report of this cycle (empty outside RUN)
  bool boot_complete = false;              ///< the devices' CiA 302 boot was complete this cycle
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
  std::uint64_t send_failures = 0;      ///< SYNC/demand/NMT/SDO/heartbeat sends not Ok
  std::uint64_t frames_received = 0;    ///< frames read by collect()
  std::uint64_t frames_rejected = 0;    ///< of which rejected by the codecs
  /// Encoder samples refused by the estimator's plausibility gate, per joint ("implausible_jump").
  std::array<std::uint64_t, 3> encoder_implausible{};
  exc::hal::RejectCounters rejects{};  ///< the bus's reject counters, per reason
};

/// The per-cycle firmware logic. Construction and configuration allocate nothing either, but are
/// not real-time; every other method is real-time: noexcept, no allocation, bounded.
class Executive {
 public:
  /// `config` must pass validate(). `law` is not owned; it is reset when RUN begins. Its
  /// diagnostics (ρ̂ for the robust adaptive law) are recorded in every RUN CycleRecord.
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

  /// Whether new parameters may be applied now: outside RUN, with no run requested.
  [[nodiscard]] bool parameters_changeable() const noexcept;
  /// New parameters (written by SDO; firmware/parameters): trajectory, estimator and supervisor
  /// parts of `config` and `law`'s gains, copied into the running law (ControlLaw::assign). The
  /// estimate, the supervisor's state and latched faults stay; the overrun window restarts
  /// empty (its length may have changed). Refused — false, nothing changed — unless
  /// parameters_changeable(), when `law` is another kind of law, or when `config` differs in
  /// what only start-up sets (period, encoder deadline, heartbeat). `config` must pass
  /// validate(). Real-time: copies only.
  bool apply_parameters(const ExecutiveConfig& config, const ControlLaw& law) noexcept;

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
  bool sync_running_ = false;
  bool network_started_ = false;  // NMT Start sent after a complete boot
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
  std::array<std::uint64_t, exc::hal::ControllerBus::kRemoteNodeCount>
      last_other_emergency_count_{};
  std::array<std::uint64_t, exc::hal::kJointCount> last_valve_status_count_{};
  std::array<std::uint32_t, exc::hal::kJointCount> valve_status_age_cycles_{};
  // Overrun window: one bit per cycle in a ring of 64-bit blocks.
  std::array<std::uint64_t, kOverrunWindowCyclesMax / 64> overrun_bits_{};
  std::uint32_t overruns_in_window_ = 0;
};

}  // namespace exc::fw
