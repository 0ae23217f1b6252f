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
//   Boot           waiting for the CiA 302 boot of every supervised node (3 encoders, 3 valves:
//                  identity checked, configuration written and read back) and for its heartbeat
//   PreOperational all nodes seen, NMT start requested; waiting until every node's heartbeat says
//                  Operational, every valve reports Hold without timeout or fault, and fresh,
//                  finite, in-range encoder data arrived on every joint for `data_valid_cycles`
//                  consecutive cycles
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
#include "exc/hal/protocol.hpp"
#include "exc/machine/machine.hpp"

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
  NodeState,       ///< a node's heartbeat reports a state other than Operational (READY, RUN)
  ValveState,      ///< a valve's status: not the commanded mode, timeout or fault bit, or missing
  EncoderImplausible,  ///< encoder samples jumping further than the joint can move, repeatedly
  // The CiA 302 boot (the record names the node, the object, the abort code or the values):
  BootTimeout,       ///< a node did not answer the boot's SDO (within the boot time)
  IdentityMismatch,  ///< 1000h or 1018h sub 1..3 differs from the configured identity
  BootSdoAbort,      ///< a node refused a boot transfer (e.g. a mapping) with an abort code
  ReadbackMismatch,  ///< an object written at boot reads back different
};
inline constexpr std::size_t kFaultCount = 18;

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
  /// Consecutive cycles with stale or repeated samples (outside or twice in the SYNC window) and
  /// no good one (0 after a good one).
  std::uint32_t stale_count = 0;
  /// Position used by the control law this cycle (measured, or predicted when missed) [rad].
  double position_rad = 0.0;
  /// Velocity used by the control law this cycle [rad/s].
  double velocity_rad_s = 0.0;
  /// Reference minus position [rad].
  double tracking_error_rad = 0.0;
  /// The control law's torque demand for this joint hit its actuator limit this cycle.
  bool torque_saturated = false;
  /// Consecutive samples the estimator refused as physically impossible (a jump beyond the
  /// joint's maximum speed times the time since the last accepted sample, plus a margin).
  std::uint32_t implausible_count = 0;
};

/// Per-node inputs of one cycle, in SupervisedNode order.
struct NodeInputs {
  /// At least one heartbeat has been received from this node since start.
  bool heartbeat_seen = false;
  /// Time since the last heartbeat [ns]; ignored while heartbeat_seen is false.
  std::int64_t heartbeat_age_ns = 0;
  /// NMT state that the node's latest heartbeat reported (meaningful once heartbeat_seen).
  exc::hal::NmtState nmt_state = exc::hal::NmtState::BootUp;
  /// EMCY frames with an error code other than 0x0000 received from this node this cycle. Each
  /// one is an event that raises Fault::Emergency, even when an error reset follows it in the
  /// same cycle.
  std::uint32_t emergency_errors = 0;
  /// CiA 301 error code of the node's latest EMCY error (the fault record's detail); 0 if none.
  std::uint16_t emergency_code = 0;
  /// The node's error condition after this cycle's EMCY frames: set by an error, cleared only by
  /// an error reset (code 0x0000). While present, Fault::Emergency stays present (no reset).
  bool emergency_present = false;
  /// The same three for the errors other than 8130h and 8250h (exc::hal::
  /// reports_controller_absence()): this cycle's events, the latest such code, and whether one
  /// is pending (no error reset since). Only the two absence reports are tolerated in BOOT and
  /// early PRE_OPERATIONAL.
  std::uint32_t emergency_other_errors = 0;
  std::uint16_t emergency_other_code = 0;
  bool emergency_other_present = false;
};

/// Per-valve inputs of one cycle (joint order), from the valve status TPDO.
struct ValveInputs {
  /// At least one status TPDO has been received from this valve since start.
  bool status_seen = false;
  /// Cycles since the latest status TPDO (0: one arrived this cycle).
  std::uint32_t status_age_cycles = 0;
  /// What the latest status reported.
  exc::hal::ValveMode actual_mode = exc::hal::ValveMode::Hold;
  bool command_timeout = false;  ///< status bit 2: no valid demand within the valve's timeout
  bool device_fault = false;     ///< status bit 3: device fault
};

/// The CiA 302 boot of the six devices, as the executive reports it from the bus.
struct BootInputs {
  /// Every device answered, has the configured identity, took its configuration and reads it
  /// back. Boot -> PreOperational (NMT start) needs it; losing it (a device was reset and is
  /// booted again) sends PreOperational back to Boot.
  bool complete = false;
  /// The boot failed; the fields below say where. A present condition (it latches its fault)
  /// until the boot is started again (the executive does so on a reset request).
  bool failed = false;
  /// One of BootTimeout, IdentityMismatch, BootSdoAbort, ReadbackMismatch.
  Fault fault = Fault::BootTimeout;
  std::uint8_t node = 0;           ///< SupervisedNode index of the device
  std::uint16_t object_index = 0;  ///< the object the failure concerns
  std::uint8_t object_subindex = 0;
  std::uint32_t abort_code = 0;  ///< CiA 301 SDO abort code (0504 0000h for a timeout)
  std::uint32_t expected = 0;    ///< mismatches: the value expected …
  std::uint32_t actual = 0;      ///< … and the value read
};

/// Everything the supervisor looks at in one cycle. Filled by the executive.
struct SupervisorInputs {
  /// Cycle time [ns] on the executive's monotonic clock (recorded with the first fault).
  std::int64_t time_ns = 0;
  std::array<JointInputs, exc::hal::kJointCount> joints{};
  std::array<NodeInputs, kSupervisedNodeCount> nodes{};
  std::array<ValveInputs, exc::hal::kJointCount> valves{};
  BootInputs boot{};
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
  /// Fault::EncoderStale when JointInputs::stale_count > this [samples]. Allowed 0..1000.
  std::uint32_t encoder_stale_count_max = 3;
  /// Node heartbeat producer period [ns] (CiA 301 0x1017). Allowed 1 ms..10 s.
  std::int64_t heartbeat_period_ns = 100'000'000;
  /// Fault::HeartbeatLost when heartbeat_age_ns > heartbeat_lost_periods * heartbeat_period_ns
  /// [periods]. Allowed 1..100.
  std::uint32_t heartbeat_lost_periods = 3;
  /// Joint ranges [rad], boom, stick, bucket (relative angles θ2, θ3, θ4).
  std::array<double, exc::hal::kJointCount> joint_min_rad = exc::machine::kJointMin_rad;
  std::array<double, exc::hal::kJointCount> joint_max_rad = exc::machine::kJointMax_rad;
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
  /// Fault::EncoderImplausible when JointInputs::implausible_count > this [samples]; up to this
  /// many impossible samples in a row are bridged by prediction. Allowed 0..1000.
  std::uint32_t encoder_implausible_count_max = 3;
  /// Fault::ValveState in READY and RUN when a valve's latest status TPDO is older than this
  /// [cycles]. The valves send it every 10th SYNC and on a change; 25 tolerates one lost status
  /// frame and catches a valve that went silent (NMT Stop) within 2.5 status periods.
  /// Allowed 1..100000.
  std::uint32_t valve_status_missing_cycles_max = 25;
  /// After the commanded valve mode changes (Hold <-> Active), a status still reporting the
  /// previous mode is accepted for this many cycles [cycles]; afterwards a fresh status in any
  /// other mode than the commanded one is Fault::ValveState. The valve applies the mode with the
  /// first demand and reports it on the next SYNC: 3 allows one late frame. Allowed 1..1000.
  std::uint32_t valve_mode_settle_cycles = 3;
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
  /// Extra detail: EMCY code, BusState value, overrun count, missed cycles, the NMT state a node
  /// reported (NodeState), the ValveStateDetail bits | actual mode << 8 (ValveState), the SDO
  /// abort code (boot faults); 0 when none.
  std::uint32_t detail = 0;
  /// Boot faults: the object (index, sub-index), the SDO abort code (BootTimeout: 0504 0000h,
  /// BootSdoAbort: the device's), and for the mismatches the value expected and the value read.
  std::uint16_t object_index = 0;
  std::uint8_t object_subindex = 0;
  std::uint32_t abort_code = 0;
  std::uint32_t expected = 0;
  std::uint32_t actual = 0;
};

/// Why a valve's status raised Fault::ValveState (bits of FaultRecord::detail's low byte).
inline constexpr std::uint32_t kValveStatusMissing = 0x01;  ///< no status TPDO for too long
inline constexpr std::uint32_t kValveModeMismatch = 0x02;   ///< not in the commanded mode
inline constexpr std::uint32_t kValveTimeoutBit = 0x04;     ///< reports its command timeout
inline constexpr std::uint32_t kValveFaultBit = 0x08;       ///< reports a device fault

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
  /// New bounds from the next update() on; the state, latched faults and counters stay (a
  /// latched fault is not cleared by new bounds). `config` must pass validate(). Real-time.
  void reconfigure(const SupervisorConfig& config) noexcept { config_ = config; }

 private:
  FaultMask evaluate(const SupervisorInputs& inputs, FaultRecord& first) noexcept;
  /// The boot is complete and every device's heartbeat is current: BOOT may end.
  [[nodiscard]] bool devices_up(const SupervisorInputs& inputs) const noexcept;
  /// Whether PRE_OPERATIONAL still tolerates a device's report of the controller's absence at
  /// `t_ns`: only after BOOT (not after a fault reset), for heartbeat_lost_periods ×
  /// heartbeat_period_ns and at least 2 × data_valid_cycles cycles.
  [[nodiscard]] bool absence_grace_open(std::int64_t t_ns) const noexcept;
  [[nodiscard]] static bool any_emergency_present(const SupervisorInputs& inputs) noexcept;
  void update_emergencies(const SupervisorInputs& inputs) noexcept;
  void update_saturation(const SupervisorInputs& inputs) noexcept;
  /// ValveStateDetail bits for one valve given the mode commanded last cycle; 0 when healthy.
  [[nodiscard]] std::uint32_t valve_condition(const ValveInputs& valve) const noexcept;
  [[nodiscard]] bool nodes_operational(const SupervisorInputs& inputs) const noexcept;

  SupervisorConfig config_;
  SupervisorState state_ = SupervisorState::Boot;
  FaultMask latched_ = 0;
  FaultRecord first_fault_{};
  std::array<bool, kSupervisedNodeCount> emergency_active_{};
  std::array<std::uint16_t, kSupervisedNodeCount> emergency_code_{};
  std::array<std::uint32_t, exc::hal::kJointCount> saturated_cycles_{};
  std::uint32_t valid_cycles_ = 0;
  std::int64_t pre_operational_since_ns_ = 0;  ///< when BOOT last ended [ns]
  std::uint32_t pre_operational_cycles_ = 0;   ///< cycles since then
  bool absence_grace_armed_ = false;           ///< PRE_OPERATIONAL entered from BOOT
  std::array<bool, kSupervisedNodeCount> other_emergency_active_{};
  std::array<std::uint16_t, kSupervisedNodeCount> other_emergency_code_{};
  CommandMode previous_command_ = CommandMode::Hold;  // what the valves were told last cycle
  std::uint32_t cycles_since_command_change_ = 0;
  bool previous_run_request_ = false;
  bool previous_reset_request_ = false;
};

[[nodiscard]] std::string_view to_string(SupervisorState state) noexcept;
[[nodiscard]] std::string_view to_string(CommandMode mode) noexcept;
[[nodiscard]] std::string_view to_string(Fault fault) noexcept;
[[nodiscard]] std::string_view to_string(SupervisedNode node) noexcept;

}  // namespace exc::fw
