#pragma once
// The arm's CAN bus: CANopen (CiA 301) on classic CAN, 11-bit identifiers, 1 Mbit/s. The
// controller is the CiA 302 manager (NMT master, SYNC producer with counter, heartbeat consumer,
// SDO client, boot of the six devices); the encoders are CiA 406 absolute rotary encoders, the
// valves CiA 408 proportional valves with the paper's manufacturer-specific joint-torque mode.
// docs/protocol.md is the human-readable specification; docs/can/excavator.dbc describes every
// frame of the default configuration for bus tools; the objects are hal/canopen's dictionaries.
//
// The frames here are those of the devices' default PDO mappings (the dictionaries'; a vendor's
// DCF may configure others, which ControllerBus follows): constants, message structs and the
// codec (codec.hpp) for tests, tools and the DBC check. Everything here is constexpr or noexcept
// and allocation-free.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "exc/hal/joints.hpp"
#include "exc/machine/machine.hpp"

namespace exc::hal {

// ---- Node ids
// ------------------------------------------------------------------------------------

// The node numbering is part of the machine description (exc/machine/machine.hpp).
using exc::machine::kControllerNode;
/// Absolute encoders, one per joint (boom, stick, bucket).
using exc::machine::kEncoderNodes;
/// Proportional valve drivers, one per joint (boom, stick, bucket).
using exc::machine::kValveNodes;
/// NMT node id 0 addresses every node.
inline constexpr std::uint8_t kAllNodes = 0x00;

constexpr std::uint8_t encoder_node(Joint joint) noexcept {
  return kEncoderNodes[index(joint)];
}
constexpr std::uint8_t valve_node(Joint joint) noexcept {
  return kValveNodes[index(joint)];
}

// ---- COB-ids (CiA 301 pre-defined connection set)
// -------------------------------------------------

inline constexpr std::uint32_t kNmtId = 0x000;
inline constexpr std::uint32_t kSyncId = 0x080;
inline constexpr std::uint32_t kEmergencyBaseId = 0x080;  ///< + node (1..127)
inline constexpr std::uint32_t kTpdo1BaseId = 0x180;  ///< + node: encoder 6004h, valve 6041h+2103h
inline constexpr std::uint32_t kRpdo1BaseId = 0x200;  ///< + node: valve 6040h + 2100h
inline constexpr std::uint32_t kTpdo2BaseId = 0x280;  ///< + node: encoder 6503h + 6505h
inline constexpr std::uint32_t kSdoResponseBaseId = 0x580;  ///< + server node
inline constexpr std::uint32_t kSdoRequestBaseId = 0x600;   ///< + server node
inline constexpr std::uint32_t kHeartbeatBaseId = 0x700;    ///< + node

constexpr std::uint32_t encoder_position_id(Joint joint) noexcept {
  return kTpdo1BaseId + encoder_node(joint);
}
constexpr std::uint32_t encoder_alarm_id(Joint joint) noexcept {
  return kTpdo2BaseId + encoder_node(joint);
}
constexpr std::uint32_t valve_demand_id(Joint joint) noexcept {
  return kRpdo1BaseId + valve_node(joint);
}
constexpr std::uint32_t valve_status_id(Joint joint) noexcept {
  return kTpdo1BaseId + valve_node(joint);
}
constexpr std::uint32_t emergency_id(std::uint8_t node) noexcept {
  return kEmergencyBaseId + node;
}
constexpr std::uint32_t heartbeat_id(std::uint8_t node) noexcept {
  return kHeartbeatBaseId + node;
}

/// True for the seven nodes of this network (controller, encoders, valves).
constexpr bool is_known_node(std::uint8_t node) noexcept {
  if (node == kControllerNode) {
    return true;
  }
  for (std::size_t i = 0; i < kJointCount; ++i) {
    if (node == kEncoderNodes[i] || node == kValveNodes[i]) {
      return true;
    }
  }
  return false;
}
/// True for the six devices (encoders and valves).
constexpr bool is_device_node(std::uint8_t node) noexcept {
  return node != kControllerNode && is_known_node(node);
}

// ---- Data length codes
// ---------------------------------------------------------------------------

inline constexpr std::uint8_t kNmtDlc = 2;
inline constexpr std::uint8_t kSyncDlc = 1;             ///< with the counter (1019h = 240)
inline constexpr std::uint8_t kEncoderPositionDlc = 4;  ///< 6004h UNSIGNED32
inline constexpr std::uint8_t kEncoderAlarmDlc = 4;     ///< 6503h + 6505h UNSIGNED16
inline constexpr std::uint8_t kValveDemandDlc = 4;      ///< 6040h UNSIGNED16 + 2100h INTEGER16
inline constexpr std::uint8_t kValveStatusDlc = 4;      ///< 6041h UNSIGNED16 + 2103h INTEGER16
inline constexpr std::uint8_t kHeartbeatDlc = 1;
inline constexpr std::uint8_t kEmergencyDlc = 8;
inline constexpr std::uint8_t kSdoDlc = 8;

// ---- SYNC counter (CiA 301 1019h = 240: 1..240, wrapping)
// ------------------------------------------

inline constexpr std::uint8_t kSyncCounterMin = 1;
inline constexpr std::uint8_t kSyncCounterMax = 240;

constexpr bool is_valid_sync_counter(std::uint8_t counter) noexcept {
  return counter >= kSyncCounterMin && counter <= kSyncCounterMax;
}
/// The counter after `counter`; 0 (no SYNC sent yet) and 240 both go to 1.
constexpr std::uint8_t next_sync_counter(std::uint8_t counter) noexcept {
  return (counter >= kSyncCounterMax || counter < kSyncCounterMin)
             ? kSyncCounterMin
             : static_cast<std::uint8_t>(counter + 1);
}

// ---- Encoder position (CiA 406 6004h)
// ------------------------------------------------------------

/// Single-turn absolute encoder resolution: 2^18 counts per revolution, count 0 = angle 0 rad
/// (exc/machine/machine.hpp).
using exc::machine::kEncoderCountsPerRev;
/// 6004h position value: 0 .. 2^18 - 1 steps; anything else is refused as out of range. The
/// controller reads it as a signed count in [-2^17, 2^17 - 1], i.e. an angle in [-π, π).
inline constexpr std::uint32_t kPositionValueMax =
    static_cast<std::uint32_t>(kEncoderCountsPerRev) - 1U;
inline constexpr std::int32_t kEncoderCountsMin = -kEncoderCountsPerRev / 2;
inline constexpr std::int32_t kEncoderCountsMax = kEncoderCountsPerRev / 2 - 1;
using exc::machine::kPi;
using exc::machine::kRadPerCount;

constexpr double counts_to_rad(std::int32_t counts) noexcept {
  return static_cast<double>(counts) * kRadPerCount;
}
/// 6004h (0 .. 2^18 - 1) as a signed count in [-2^17, 2^17 - 1].
constexpr std::int32_t position_value_to_counts(std::uint32_t value) noexcept {
  const auto counts =
      static_cast<std::int32_t>(value % static_cast<std::uint32_t>(kEncoderCountsPerRev));
  return counts > kEncoderCountsMax ? counts - kEncoderCountsPerRev : counts;
}
/// A signed count as 6004h.
constexpr std::uint32_t counts_to_position_value(std::int32_t counts) noexcept {
  const std::int32_t wrapped = counts < 0 ? counts + kEncoderCountsPerRev : counts;
  return static_cast<std::uint32_t>(wrapped) % static_cast<std::uint32_t>(kEncoderCountsPerRev);
}

/// Angle [rad] to the nearest count, wrapped into [-π, π) as a single-turn encoder does. A
/// non-finite angle gives 0 (callers flag it; see PlantBus).
inline std::int32_t rad_to_counts(double position_rad) noexcept {
  if (!std::isfinite(position_rad)) {
    return 0;
  }
  double wrapped = std::remainder(position_rad, 2.0 * kPi);  // [-π, π]
  auto counts = static_cast<std::int64_t>(std::llround(wrapped / kRadPerCount));
  if (counts > kEncoderCountsMax) {
    counts -= kEncoderCountsPerRev;
  }
  if (counts < kEncoderCountsMin) {
    counts += kEncoderCountsPerRev;
  }
  return static_cast<std::int32_t>(counts);
}

/// CiA 406 6503h alarm bit 0: position error (the encoder's position value is not usable).
inline constexpr std::uint16_t kEncoderAlarmPositionError = 0x0001;

// ---- Valves (CiA 408 device state machine, joint-torque mode)
// ---------------------------------------

/// Actuator torque limits [N·m] per joint (boom, stick, bucket). Demands beyond are refused.
using exc::machine::kTorqueLimits_Nm;
/// The valves' torque setpoint scale (their 2101h, written at boot) [N·m per LSB].
using exc::machine::kTorqueScale_Nm_per_lsb;

/// The valve device states the controller commands and supervises (CiA 408 via Moog's manuals;
/// docs/canopen.md): the control word 6040h selects one, the status word 6041h reports it.
enum class ValveMode : std::uint8_t {
  Disabled = 0,  ///< power stage off, spool centred by its springs
  Hold = 1,      ///< load-holding: spool centred actively, the joint is locked
  Active = 2,    ///< follows the torque demand
};

/// 6040h control word: the commands of the three states (Moog: bits MHD = xx1, x11, 111) and
/// bit 3 R (reset fault); bits 4..15 are not used by the valve and refused.
inline constexpr std::uint16_t kControlWordDisabled = 0x0001;
inline constexpr std::uint16_t kControlWordHold = 0x0003;
inline constexpr std::uint16_t kControlWordActive = 0x0007;
inline constexpr std::uint16_t kControlWordResetFault = 0x0008;
inline constexpr std::uint16_t kControlWordReserved = 0xFFF0;

/// 6041h status word bits 0..3 (R M H D) per device state, and the other bits a valve may set.
inline constexpr std::uint16_t kStatusWordStateMask = 0x000F;
inline constexpr std::uint16_t kStatusWordNotReady = 0x0000;
inline constexpr std::uint16_t kStatusWordInit = 0x0008;
inline constexpr std::uint16_t kStatusWordDisabled = 0x0009;
inline constexpr std::uint16_t kStatusWordHold = 0x000B;
inline constexpr std::uint16_t kStatusWordActive = 0x000F;
inline constexpr std::uint16_t kStatusWordFaultDisabled = 0x0001;
inline constexpr std::uint16_t kStatusWordFaultHold = 0x0003;
inline constexpr std::uint16_t kStatusWordReady = 0x0008;  ///< bit 3 R: clear in the fault states

constexpr std::uint16_t control_word(ValveMode mode) noexcept {
  switch (mode) {
    case ValveMode::Disabled:
      return kControlWordDisabled;
    case ValveMode::Hold:
      return kControlWordHold;
    case ValveMode::Active:
      return kControlWordActive;
  }
  return kControlWordHold;
}

/// What a status word says: the state as a ValveMode (the fault states hold or disable; INIT and
/// NOT READY count as Disabled), and whether the valve is in a fault state.
struct ValveStatusWord {
  ValveMode mode = ValveMode::Disabled;
  bool fault = false;
  bool known = false;  ///< bits 0..3 are one of the seven states of the table
};
constexpr ValveStatusWord decode_status_word(std::uint16_t status_word) noexcept {
  switch (status_word & kStatusWordStateMask) {
    case kStatusWordActive:
      return {ValveMode::Active, false, true};
    case kStatusWordHold:
      return {ValveMode::Hold, false, true};
    case kStatusWordDisabled:
    case kStatusWordInit:
    case kStatusWordNotReady:
      return {ValveMode::Disabled, false, true};
    case kStatusWordFaultHold:
      return {ValveMode::Hold, true, true};
    case kStatusWordFaultDisabled:
      return {ValveMode::Disabled, true, true};
    default:
      return {ValveMode::Disabled, false, false};
  }
}
constexpr std::uint16_t status_word(ValveMode mode, bool fault) noexcept {
  if (fault) {
    return mode == ValveMode::Disabled ? kStatusWordFaultDisabled : kStatusWordFaultHold;
  }
  switch (mode) {
    case ValveMode::Disabled:
      return kStatusWordDisabled;
    case ValveMode::Hold:
      return kStatusWordHold;
    case ValveMode::Active:
      return kStatusWordActive;
  }
  return kStatusWordHold;
}

// ---- NMT
// -----------------------------------------------------------------------------------------

enum class NmtCommand : std::uint8_t {
  Start = 0x01,
  Stop = 0x02,
  EnterPreOperational = 0x80,
  ResetNode = 0x81,
  ResetCommunication = 0x82,
};

/// NMT state as carried by the heartbeat (0 = the boot-up message).
enum class NmtState : std::uint8_t {
  BootUp = 0x00,
  Stopped = 0x04,
  Operational = 0x05,
  PreOperational = 0x7F,
};

// ---- EMCY error codes (CiA 301 table 21 and device-specific)
// --------------------------------------

inline constexpr std::uint16_t kEmcyNoError = 0x0000;  ///< error reset / no error
inline constexpr std::uint16_t kEmcyGeneric = 0x1000;
inline constexpr std::uint16_t kEmcyDeviceHardware = 0x5000;  ///< valve: device fault
inline constexpr std::uint16_t kEmcySensor = 0x7300;          ///< encoder: position sensor fault
inline constexpr std::uint16_t kEmcyCommunication = 0x8100;
inline constexpr std::uint16_t kEmcyHeartbeatLost = 0x8130;  ///< consumer heartbeat timeout
inline constexpr std::uint16_t kEmcyPdoLength = 0x8210;      ///< PDO not processed: length
inline constexpr std::uint16_t kEmcyRpdoTimeout = 0x8250;    ///< valve: command timeout → hold
/// The two EMCY codes with which a device reports that no controller is there: its heartbeat
/// consumer lost the controller (8130h) or its demand RPDO's deadline passed (8250h). Every valve
/// sends both when a controller stops; the next one clears them with its heartbeat and demands.
constexpr bool reports_controller_absence(std::uint16_t error_code) noexcept {
  return error_code == kEmcyHeartbeatLost || error_code == kEmcyRpdoTimeout;
}
/// Error register (object 1001h) bits.
inline constexpr std::uint8_t kErrorRegisterGeneric = 0x01;
inline constexpr std::uint8_t kErrorRegisterCommunication = 0x10;

/// Age [ns] reported for a node or a demand never received.
inline constexpr std::int64_t kNeverSeen_ns = std::numeric_limits<std::int64_t>::max();

// ---- Decoded messages (the default mapping's frames)
// ----------------------------------------------------

struct NmtMessage {
  NmtCommand command = NmtCommand::Start;
  std::uint8_t node = kAllNodes;  ///< target node, 0 = all
};

struct SyncMessage {
  std::uint8_t counter = kSyncCounterMin;  ///< 1..240
};

/// Encoder TPDO1 (0x180 + node): 6004h position value [steps, 0 .. 2^18 - 1].
struct EncoderPosition {
  Joint joint = Joint::Boom;
  std::uint32_t position_value = 0;
  [[nodiscard]] constexpr std::int32_t counts() const noexcept {
    return position_value_to_counts(position_value);
  }
};

/// Encoder TPDO2 (0x280 + node): 6503h alarms, 6505h warnings (sent on change).
struct EncoderAlarms {
  Joint joint = Joint::Boom;
  std::uint16_t alarms = 0;
  std::uint16_t warnings = 0;
};

/// Valve RPDO1 (0x200 + node): 6040h control word and 2100h torque setpoint (× the joint's
/// 2101h scale, kTorqueScale_Nm_per_lsb here).
struct ValveDemand {
  Joint joint = Joint::Boom;
  double torque_Nm = 0.0;  ///< on decode: the exact quantised value
  ValveMode mode = ValveMode::Hold;
  /// The control word's reset-fault bit (kControlWordResetFault), with any of the commands.
  bool reset_fault = false;
};

/// Valve TPDO1 (0x180 + node): 6041h status word and 2103h torque actual value.
struct ValveStatus {
  Joint joint = Joint::Boom;
  ValveMode mode = ValveMode::Hold;
  bool fault = false;            ///< the status word's state is a fault state
  bool command_timeout = false;  ///< (the controller's view: an active EMCY 8250h)
  std::uint16_t status_word = kStatusWordHold;
  double torque_actual_Nm = 0.0;
};

struct Heartbeat {
  std::uint8_t node = kControllerNode;
  NmtState state = NmtState::PreOperational;
};

/// EMCY (0x080 + node): error code, error register, 5 manufacturer bytes.
struct Emergency {
  std::uint8_t node = kControllerNode;
  std::uint16_t error_code = kEmcyNoError;
  std::uint8_t error_register = 0;
  std::array<std::uint8_t, 5> manufacturer{};
};

}  // namespace exc::hal
