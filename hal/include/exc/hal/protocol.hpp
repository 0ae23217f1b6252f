#pragma once
// The arm's CAN protocol: a CANopen-style profile (CiA 301 NMT/SYNC/EMCY/heartbeat, CiA 406
// encoder position, CiA 408-style valve device states) on classic CAN, 11-bit ids, 1 Mbit/s.
// docs/protocol.md is the human-readable specification; docs/can/excavator.dbc describes every
// frame for bus tools. Everything here is constexpr or noexcept and allocation-free.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "exc/hal/joints.hpp"

namespace exc::hal {

// ---- Node ids
// ------------------------------------------------------------------------------------

inline constexpr std::uint8_t kControllerNode = 0x01;
/// Absolute encoders, one per joint (boom, stick, bucket).
inline constexpr std::array<std::uint8_t, kJointCount> kEncoderNodes{0x11, 0x12, 0x13};
/// Proportional valve drivers, one per joint (boom, stick, bucket).
inline constexpr std::array<std::uint8_t, kJointCount> kValveNodes{0x21, 0x22, 0x23};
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
inline constexpr std::uint32_t kTpdo1BaseId = 0x180;      ///< + node: encoder position
inline constexpr std::uint32_t kRpdo1BaseId = 0x200;      ///< + node: valve torque demand
inline constexpr std::uint32_t kTpdo2BaseId = 0x280;      ///< + node: valve status
inline constexpr std::uint32_t kHeartbeatBaseId = 0x700;  ///< + node

constexpr std::uint32_t encoder_position_id(Joint joint) noexcept {
  return kTpdo1BaseId + encoder_node(joint);
}
constexpr std::uint32_t valve_demand_id(Joint joint) noexcept {
  return kRpdo1BaseId + valve_node(joint);
}
constexpr std::uint32_t valve_status_id(Joint joint) noexcept {
  return kTpdo2BaseId + valve_node(joint);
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

// ---- Data length codes
// ---------------------------------------------------------------------------

inline constexpr std::uint8_t kNmtDlc = 2;
inline constexpr std::uint8_t kSyncDlc = 1;
inline constexpr std::uint8_t kEncoderPositionDlc = 6;
inline constexpr std::uint8_t kValveDemandDlc = 5;
inline constexpr std::uint8_t kValveStatusDlc = 3;
inline constexpr std::uint8_t kHeartbeatDlc = 1;
inline constexpr std::uint8_t kEmergencyDlc = 8;

// ---- SYNC counter (CiA 301: 1..240, wrapping)
// ----------------------------------------------------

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

// ---- Encoder position (CiA 406 semantics)
// --------------------------------------------------------

/// Single-turn absolute encoder resolution: 2^18 counts per revolution, count 0 = angle 0 rad.
inline constexpr std::int32_t kEncoderCountsPerRev = 262144;
/// Positions are reported in [-2^17, 2^17 - 1] counts, i.e. [-π, π) rad; anything else is
/// rejected as out of range.
inline constexpr std::int32_t kEncoderCountsMin = -kEncoderCountsPerRev / 2;
inline constexpr std::int32_t kEncoderCountsMax = kEncoderCountsPerRev / 2 - 1;
inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kRadPerCount = 2.0 * kPi / static_cast<double>(kEncoderCountsPerRev);

/// Encoder status byte bits. A sample is usable when Valid is set and Error is clear.
inline constexpr std::uint8_t kEncoderStatusValid = 0x01;     ///< position valid
inline constexpr std::uint8_t kEncoderStatusWarning = 0x02;   ///< e.g. weak magnet/signal
inline constexpr std::uint8_t kEncoderStatusError = 0x04;     ///< sensor fault, position unusable
inline constexpr std::uint8_t kEncoderStatusReserved = 0xF8;  ///< must be zero

constexpr double counts_to_rad(std::int32_t counts) noexcept {
  return static_cast<double>(counts) * kRadPerCount;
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

// ---- Valve torque demand
// -------------------------------------------------------------------------

/// Actuator torque limits [N·m] per joint (boom, stick, bucket). Demands beyond are refused.
inline constexpr std::array<double, kJointCount> kTorqueLimits_Nm{5.0e5, 2.5e5, 8.0e4};
/// int16 demand scaling [N·m per LSB] per joint: range ±32767 LSB = ±655 340 / ±327 670 /
/// ±131 068 N·m covers the limits; resolution 4e-5 .. 5e-5 of each limit.
inline constexpr std::array<double, kJointCount> kTorqueScale_Nm_per_lsb{20.0, 10.0, 4.0};

/// CiA 408-style valve device states, as commanded in the RPDO control word and reported in the
/// valve status TPDO.
enum class ValveMode : std::uint8_t {
  Disabled = 0,  ///< power stage off, spool centred by its springs
  Hold = 1,      ///< load-holding: spool centred actively, the joint is locked
  Active = 2,    ///< follows the torque demand
};

/// Valve control word (RPDO) and status word (TPDO2) bits. Bits 0..1 carry the ValveMode.
inline constexpr std::uint16_t kValveModeMask = 0x0003;
inline constexpr std::uint16_t kValveControlReserved = 0xFFFC;       ///< must be zero
inline constexpr std::uint16_t kValveStatusCommandTimeout = 0x0004;  ///< no valid demand in time
inline constexpr std::uint16_t kValveStatusFault = 0x0008;           ///< device fault (see EMCY)
inline constexpr std::uint16_t kValveStatusReserved = 0xFFF0;        ///< must be zero

// ---- NMT
// -----------------------------------------------------------------------------------------

enum class NmtCommand : std::uint8_t {
  Start = 0x01,
  Stop = 0x02,
  EnterPreOperational = 0x80,
  ResetNode = 0x81,
  ResetCommunication = 0x82,
};

/// NMT state as carried by the heartbeat.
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
inline constexpr std::uint16_t kEmcyDeviceHardware = 0x5000;
inline constexpr std::uint16_t kEmcySensor = 0x7300;  ///< encoder: position sensor fault
inline constexpr std::uint16_t kEmcyCommunication = 0x8100;
inline constexpr std::uint16_t kEmcyHeartbeatLost = 0x8130;  ///< consumer heartbeat timeout
inline constexpr std::uint16_t kEmcyPdoLength = 0x8210;      ///< PDO not processed: length
inline constexpr std::uint16_t kEmcyRpdoTimeout = 0x8250;    ///< valve: command timeout → hold
/// Error register (object 1001h) bits.
inline constexpr std::uint8_t kErrorRegisterGeneric = 0x01;
inline constexpr std::uint8_t kErrorRegisterCommunication = 0x10;

/// Age [ns] reported for a node or a demand never received.
inline constexpr std::int64_t kNeverSeen_ns = std::numeric_limits<std::int64_t>::max();

// ---- Decoded messages
// ----------------------------------------------------------------------------

struct NmtMessage {
  NmtCommand command = NmtCommand::Start;
  std::uint8_t node = kAllNodes;  ///< target node, 0 = all
};

struct SyncMessage {
  std::uint8_t counter = kSyncCounterMin;  ///< 1..240
};

/// Encoder TPDO1 (0x180 + node): int32 position [counts], status byte, SYNC counter answered.
struct EncoderPosition {
  Joint joint = Joint::Boom;
  std::int32_t position_counts = 0;
  std::uint8_t status = kEncoderStatusValid;
  std::uint8_t sync_counter = kSyncCounterMin;
};

/// Valve RPDO1 (0x200 + node): int16 torque demand (per-joint scale), control word, SYNC counter.
struct ValveDemand {
  Joint joint = Joint::Boom;
  double torque_Nm = 0.0;  ///< on decode: the exact quantised value
  ValveMode mode = ValveMode::Hold;
  std::uint8_t sync_counter = kSyncCounterMin;
};

/// Valve TPDO2 (0x280 + node): status word and the SYNC counter of the last demand applied
/// (0 = none yet).
struct ValveStatus {
  Joint joint = Joint::Boom;
  ValveMode mode = ValveMode::Hold;
  bool command_timeout = false;
  bool fault = false;
  std::uint8_t last_demand_counter = 0;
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
