#pragma once
// The device side of the protocol on one CanPort: emulates the three absolute encoders and the
// three proportional valve drivers (what the plant node and the lockstep simulator put on the bus).
#include <array>
#include <cstdint>

#include "exc/hal/can_port.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/codec.hpp"
#include "exc/hal/joints.hpp"
#include "exc/hal/protocol.hpp"
#include "exc/hal/reject.hpp"

namespace exc::hal {

struct PlantBusConfig {
  /// A valve that has no valid demand for this long falls back to Hold (load holding) and sends
  /// EMCY 0x8250 once [ns]. Counted from the last accepted demand or from entering Operational.
  std::int64_t command_timeout_ns = 10'000'000;
  /// Heartbeat producer time of every emulated node [ns]; nodes are staggered over the period.
  std::int64_t heartbeat_period_ns = 100'000'000;
  /// Consumer heartbeat time for the controller (0x701) [ns]; 0 disables. When it expires after
  /// having been heard, every valve holds and sends EMCY 0x8130.
  std::int64_t controller_heartbeat_timeout_ns = 0;
  /// Valve status TPDO2 every this many SYNCs (staggered by joint), and at once on any change.
  std::uint8_t valve_status_every_syncs = 10;
  /// Start in Operational instead of Pre-operational (the controller then needs no NMT Start).
  bool start_operational = false;
};

/// One valve driver's view of its command, after timeouts and state handling.
struct ValveCommand {
  double torque_Nm = 0.0;  ///< last accepted demand (quantised); see effective_torque_Nm()
  ValveMode demanded_mode = ValveMode::Hold;  ///< as last commanded
  ValveMode mode = ValveMode::Hold;           ///< effective device state
  std::uint8_t sync_counter = 0;  ///< SYNC counter of the last accepted demand (0: none)
  std::int64_t received_ns = 0;   ///< plant clock when it was accepted
  bool received = false;
  bool command_timeout = false;
  bool fault = false;
  /// The torque the valve applies: the demand when Active, else 0.
  [[nodiscard]] double effective_torque_Nm() const noexcept {
    return mode == ValveMode::Active ? torque_Nm : 0.0;
  }
};

struct PlantPollResult {
  std::uint32_t frames = 0;
  std::uint32_t rejected = 0;
  std::uint32_t syncs = 0;  ///< SYNCs answered
  bool port_down = false;
};

/// Device side. Real-time: every method except the constructor is noexcept and allocation-free.
class PlantBus {
 public:
  PlantBus(CanPort& port, const Clock& clock, const PlantBusConfig& config = {}) noexcept;

  /// Joint positions [rad] the encoders report from now on (quantised to counts, wrapped to
  /// [-π, π)). A non-finite position is reported with the Error status bit and 0 counts.
  void set_positions(const std::array<double, kJointCount>& position_rad) noexcept;
  /// Fault injection: status byte reported by one encoder (default Valid; reserved bits are
  /// cleared). Setting or clearing the Error bit sends EMCY 0x7300 / 0x0000 from that encoder.
  void set_encoder_status(Joint joint, std::uint8_t status) noexcept;
  /// Fault injection: a silent encoder stops answering SYNC.
  void set_encoder_silent(Joint joint, bool silent) noexcept;
  /// Fault injection: a valve fault forces Hold, sets the fault bit and sends EMCY 0x5000.
  void set_valve_fault(Joint joint, bool fault) noexcept;

  /// Read every frame due now (at most max_frames), answer SYNC with the encoder PDOs, take valve
  /// demands and NMT commands; then run the timers (command timeouts, heartbeats). On the first
  /// call every node sends its boot-up heartbeat.
  PlantPollResult poll(std::int64_t deadline_ns, std::uint32_t max_frames = 64) noexcept;

  [[nodiscard]] const ValveCommand& valve(Joint joint) const noexcept {
    return valves_[index(joint)];
  }
  /// now − time of the last accepted demand [ns], kNeverSeen_ns if none.
  [[nodiscard]] std::int64_t demand_age_ns(Joint joint) const noexcept;
  [[nodiscard]] NmtState encoder_state(Joint joint) const noexcept {
    return encoder_state_[index(joint)];
  }
  [[nodiscard]] NmtState valve_state(Joint joint) const noexcept {
    return valve_state_[index(joint)];
  }
  [[nodiscard]] std::uint8_t last_sync_counter() const noexcept { return last_sync_; }
  /// now − last controller heartbeat [ns], kNeverSeen_ns if none.
  [[nodiscard]] std::int64_t controller_heartbeat_age_ns() const noexcept;
  [[nodiscard]] NmtState controller_state() const noexcept { return controller_state_; }

  /// Send an EMCY from one of the emulated nodes (encoders or valves).
  SendStatus send_emergency(std::uint8_t node, std::uint16_t error_code,
                            std::uint8_t error_register = kErrorRegisterGeneric) noexcept;

  [[nodiscard]] const RejectCounters& rejects() const noexcept { return rejects_; }
  [[nodiscard]] std::uint64_t syncs_answered() const noexcept { return syncs_answered_; }

 private:
  static constexpr std::size_t kNodeCount = 2 * kJointCount;

  RejectReason handle(const CanFrame& frame, PlantPollResult& result) noexcept;
  RejectReason handle_sync(const CanFrame& frame) noexcept;
  RejectReason handle_demand(const CanFrame& frame) noexcept;
  void handle_nmt(const NmtMessage& message) noexcept;
  void apply_nmt(NmtState& state, NmtCommand command, std::uint8_t node, bool is_valve,
                 std::size_t joint) noexcept;
  void boot() noexcept;
  void update_valves(std::int64_t now_ns) noexcept;
  void send_valve_status(std::size_t joint) noexcept;
  void run_heartbeats(std::int64_t now_ns) noexcept;
  [[nodiscard]] NmtState node_state(std::size_t slot) const noexcept;

  CanPort& port_;
  const Clock& clock_;
  PlantBusConfig config_;
  bool booted_ = false;
  std::array<std::int32_t, kJointCount> counts_{};
  std::array<std::uint8_t, kJointCount> encoder_status_{kEncoderStatusValid, kEncoderStatusValid,
                                                        kEncoderStatusValid};
  std::array<bool, kJointCount> position_finite_{true, true, true};
  std::array<bool, kJointCount> encoder_silent_{};
  std::array<NmtState, kJointCount> encoder_state_{};
  std::array<NmtState, kJointCount> valve_state_{};
  std::array<ValveCommand, kJointCount> valves_{};
  std::array<std::int64_t, kJointCount> timeout_start_ns_{};
  std::array<bool, kJointCount> status_dirty_{};
  std::array<std::int64_t, kNodeCount> next_heartbeat_ns_{};
  std::uint8_t last_sync_ = 0;
  std::uint64_t syncs_answered_ = 0;
  bool controller_heard_ = false;
  std::int64_t controller_heartbeat_ns_ = 0;
  NmtState controller_state_ = NmtState::BootUp;
  RejectCounters rejects_{};
};

}  // namespace exc::hal
