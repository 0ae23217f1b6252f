#pragma once
// The supervisor: the safety state machine of the ECU program.
//
// A pure state machine. The executive gathers one SupervisorInputs record per 1 ms control cycle
// (encoder freshness, node heartbeats, EMCY, bus state, overruns, operator requests) and calls
// Supervisor::update(); the returned SupervisorOutput says which state the firmware is in and
// whether the valves follow the control law (CommandMode::Track, only in RUN) or are commanded to
// hold (CommandMode::Hold, every other state). No I/O, no clock (time comes in the inputs), no
// heap, no exceptions. The fault table with reaction times is in docs/safety.md.
//
// States:
//   Boot           waiting for the heartbeat of every supervised node (3 encoders, 3 valves)
//   PreOperational all nodes seen, NMT start requested; waiting for fresh, finite, in-range encoder
//                  data on every joint for `data_valid_cycles` consecutive cycles
//   Ready          data valid, valves at hold, waiting for a run request (rising edge)
//   Run            the control law's output goes to the valves
//   Fault          latched, valves at hold; a reset request (rising edge) returns to
//                  PreOperational only when no fault condition is present any more
//   Stopped        commanded clean stop (SIGTERM): hold, terminal
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "exc/hal/can_port.hpp"
#include "exc/hal/joints.hpp"

namespace exc::fw {

enum class SupervisorState : std::uint8_t { Boot, PreOperational, Ready, Run, Fault, Stopped };

/// What the executive sends to the valves this cycle.
enum class CommandMode : std::uint8_t {
  Hold,   ///< valves commanded to hold (closed centre, joints locked)
  Track,  ///< the control law's command goes to the valves
};

/// Fault kinds. Values are bit positions in a FaultMask; when several faults are raised in the same
/// cycle the one with the lowest value becomes the first-fault record.
enum class Fault : std::uint8_t {
  BusOff,          ///< CAN controller bus-off
  BusDown,         ///< CAN interface down / closed / peer unreachable
  HeartbeatLost,   ///< a node's heartbeat older than the timeout
  Emergency,       ///< a node sent an EMCY with a non-zero error code
  OverrunStorm,    ///< too many control-cycle overruns in the executive's window
  NonFiniteState,  ///< joint position or velocity NaN or infinite
  JointLimit,      ///< joint position beyond its range by more than the margin
  EncoderMissing,  ///< no fresh encoder sample for too many consecutive cycles
  EncoderStale,    ///< too many consecutive stale or repeated encoder counters
  TrackingError,   ///< |tracking error| above the bound (RUN only)
  Saturation,      ///< torque demand saturated for too many consecutive cycles (RUN only)
};
inline constexpr std::size_t kFaultCount = 11;

/// Bitmask of faults: bit i set <=> Fault(i).
using FaultMask = std::uint32_t;
static_assert(kFaultCount <= 32);

constexpr FaultMask fault_bit(Fault fault) noexcept {
  return FaultMask{1} << static_cast<unsigned>(fault);
}
constexpr bool has_fault(FaultMask mask, Fault fault) noexcept {
  return (mask & fault_bit(fault)) != 0;
}

/// The CANopen nodes the controller supervises, in this order in SupervisorInputs::nodes: the
/// three encoders then the three valves, each in joint order (boom, stick, bucket), i.e. the
/// protocol's encoder node ids followed by its valve node ids.
enum class SupervisedNode : std::uint8_t {
  EncoderBoom,
  EncoderStick,
  EncoderBucket,
  ValveBoom,
  ValveStick,
  ValveBucket,
};
inline constexpr std::size_t kSupervisedNodeCount = 6;

/// Per-joint inputs of one cycle. Joint order boom, stick, bucket.
struct JointInputs {
  /// A new encoder sample for this joint arrived this cycle.
  bool sample_fresh = false;
  /// Consecutive cycles without a fresh sample, as counted by the executive (0 when fresh).
  std::uint32_t missed_cycles = 0;
  /// Consecutive samples whose sequence counter was stale or repeated (0 after a good one).
  std::uint32_t stale_counter_count = 0;
  /// Position used by the control law this cycle (measured, or predicted when missed) [rad].
  double position_rad = 0.0;
  /// Velocity used by the control law this cycle [rad/s].
  double velocity_rad_s = 0.0;
  /// Reference minus position [rad].
  double tracking_error_rad = 0.0;
  /// The control law's torque demand for this joint hit its actuator limit this cycle.
  bool torque_saturated = false;
};

/// Per-node inputs of one cycle, in SupervisedNode order.
struct NodeInputs {
  /// At least one heartbeat has been received from this node since start.
  bool heartbeat_seen = false;
  /// Time since the last heartbeat [ns]; ignored while heartbeat_seen is false.
  std::int64_t heartbeat_age_ns = 0;
  /// An EMCY frame from this node was received this cycle.
  bool emergency_received = false;
  /// Its CiA 301 emergency error code. 0x0000 ("error reset / no error") clears the node's
  /// emergency condition; any other code raises Fault::Emergency and keeps it present.
  std::uint16_t emergency_code = 0;
};

/// Everything the supervisor looks at in one cycle. Filled by the executive.
struct SupervisorInputs {
  /// Cycle time [ns] on the executive's monotonic clock (recorded with the first fault).
  std::int64_t time_ns = 0;
  std::array<JointInputs, exc::hal::kJointCount> joints{};
  std::array<NodeInputs, kSupervisedNodeCount> nodes{};
  exc::hal::BusState bus_state = exc::hal::BusState::Active;
  /// Control-cycle overruns in the executive's sliding window (see SupervisorConfig).
  std::uint32_t overruns_in_window = 0;
  /// Operator requests. run and reset act on their rising edge (false -> true) so that a request
  /// held across a fault never restarts the arm by itself; stop acts whenever it is true.
  bool run_request = false;
  bool stop_request = false;
  bool reset_request = false;
};

/// Thresholds. Every field carries its unit; defaults are the shipped values (docs/safety.md).
struct SupervisorConfig {
  /// Fault::EncoderMissing when JointInputs::missed_cycles > this [cycles]. One missed cycle is
  /// bridged by prediction; 5 = 5 ms at 1 kHz. Allowed 1..1000.
  std::uint32_t encoder_missing_cycles_max = 5;
  /// Fault::EncoderStale when JointInputs::stale_counter_count > this [samples]. Allowed 0..1000.
  std::uint32_t encoder_stale_count_max = 3;
  /// Node heartbeat producer period [ns] (CiA 301 0x1017). Allowed 1 ms..10 s.
  std::int64_t heartbeat_period_ns = 100'000'000;
  /// Fault::HeartbeatLost when heartbeat_age_ns > heartbeat_lost_periods * heartbeat_period_ns
  /// [periods]. Allowed 1..100.
  std::uint32_t heartbeat_lost_periods = 3;
  /// Joint ranges [rad], boom, stick, bucket (relative angles θ2, θ3, θ4).
  std::array<double, exc::hal::kJointCount> joint_min_rad{-1.05, -2.70, -2.60};
  std::array<double, exc::hal::kJointCount> joint_max_rad{0.79, -0.60, 0.50};
  /// Fault::JointLimit when a position leaves [min - margin, max + margin] [rad]. The margin
  /// absorbs encoder noise and overshoot at the range ends. Allowed 0..0.5.
  double joint_limit_margin_rad = 0.02;
  /// Fault::TrackingError when |tracking_error_rad| > this, per joint [rad]. Allowed (0, 3.2].
  std::array<double, exc::hal::kJointCount> tracking_error_max_rad{0.15, 0.15, 0.20};
  /// Fault::Saturation when a joint's torque is saturated for > this many consecutive RUN cycles
  /// [cycles]; 500 = 0.5 s. Allowed 1..100000.
  std::uint32_t saturation_cycles_max = 500;
  /// Fault::OverrunStorm when overruns_in_window > this [overruns]. Allowed 0..100000.
  std::uint32_t overruns_in_window_max = 10;
  /// Length of the executive's overrun window [cycles] (documents the input; the executive keeps
  /// the window). Allowed 1..100000.
  std::uint32_t overrun_window_cycles = 1000;
  /// PreOperational -> Ready after this many consecutive cycles with a fresh, finite, in-range
  /// sample on every joint [cycles]. Allowed 1..100000.
  std::uint32_t data_valid_cycles = 10;
};

/// Returns an empty view when `config` is acceptable, otherwise a message naming the first bad
/// field and its allowed range. Configuration time.
[[nodiscard]] std::string_view validate(const SupervisorConfig& config) noexcept;

/// What the first fault since the last reset was, when, and where.
struct FaultRecord {
  enum class Subject : std::uint8_t { None, Joint, Node };
  bool valid = false;
  Fault fault = Fault::BusOff;
  std::int64_t time_ns = 0;
  Subject subject = Subject::None;
  /// Joint index (exc::hal::Joint) or SupervisedNode index, per `subject`.
  std::uint8_t index = 0;
  /// Extra detail: EMCY code, BusState value, overrun count, missed cycles; 0 when none.
  std::uint32_t detail = 0;
};

struct SupervisorOutput {
  SupervisorState state = SupervisorState::Boot;
  CommandMode command_mode = CommandMode::Hold;
  /// Fault conditions present this cycle (of the monitors enabled in the current state).
  FaultMask active_faults = 0;
  /// Faults raised since the last reset (latched).
  FaultMask latched_faults = 0;
  /// Faults latched for the first time this cycle; fault_raised == (raised_faults != 0).
  FaultMask raised_faults = 0;
  bool fault_raised = false;
  /// True on the cycle the supervisor enters PreOperational: the executive sends NMT start.
  bool nmt_start_request = false;
  /// Short static text why the supervisor is where it is (never dangling, never allocated).
  std::string_view reason{};
};

/// The safety state machine.
class Supervisor {
 public:
  /// Configuration time. `config` must pass validate(); the constructor does not check it again.
  explicit Supervisor(const SupervisorConfig& config = SupervisorConfig{}) noexcept;

  /// One supervision step. Real-time: noexcept, no allocation, bounded loops, no I/O, no clock.
  SupervisorOutput update(const SupervisorInputs& inputs) noexcept;

  [[nodiscard]] SupervisorState state() const noexcept { return state_; }
  [[nodiscard]] FaultMask latched_faults() const noexcept { return latched_; }
  [[nodiscard]] const FaultRecord& first_fault() const noexcept { return first_fault_; }
  [[nodiscard]] const SupervisorConfig& config() const noexcept { return config_; }

 private:
  FaultMask evaluate(const SupervisorInputs& inputs, FaultRecord& first) noexcept;
  void update_emergencies(const SupervisorInputs& inputs) noexcept;
  void update_saturation(const SupervisorInputs& inputs) noexcept;

  SupervisorConfig config_;
  SupervisorState state_ = SupervisorState::Boot;
  FaultMask latched_ = 0;
  FaultRecord first_fault_{};
  std::array<bool, kSupervisedNodeCount> emergency_active_{};
  std::array<std::uint16_t, kSupervisedNodeCount> emergency_code_{};
  std::array<std::uint32_t, exc::hal::kJointCount> saturated_cycles_{};
  std::uint32_t valid_cycles_ = 0;
  bool previous_run_request_ = false;
  bool previous_reset_request_ = false;
};

[[nodiscard]] std::string_view to_string(SupervisorState state) noexcept;
[[nodiscard]] std::string_view to_string(CommandMode mode) noexcept;
[[nodiscard]] std::string_view to_string(Fault fault) noexcept;
[[nodiscard]] std::string_view to_string(SupervisedNode node) noexcept;

}  // namespace exc::fw
