#pragma once
// The controller's (firmware's) side of the bus on any CanPort: a CiA 302 manager. Its own node
// is an exc::canopen manager::Controller (dictionary with 1F80h..1F89h and the process data
// arrays, NMT slave in Operational from construction, heartbeat producer 1017h, heartbeat
// consumer 1016h of the six devices, SDO server for tools, PDO engine); around it:
//   - the SYNC producer with counter (1005h bit 30, 1019h = 240), timed by the caller (one
//     send_sync() per control cycle), not by 1006h;
//   - one SDO client per device in an SdoClientPool, and the CiA 302 boot sequencer on them
//     (start_boot(): identity, configuration, read-back of each device, exc/canopen/boot.hpp);
//     service() runs it within a per-cycle frame budget, after the cycle's PDOs;
//   - RPDOs and TPDOs as the devices' boot plans map them (NetworkPlan::manager): encoder j's
//     position TPDO is the manager's RPDO j, valve j's status TPDO its RPDO 3 + j, valve j's
//     demand RPDO its TPDO j;
//   - freshness from the SYNC window: an encoder PDO counts for the current cycle when its
//     receive timestamp lies in [t_SYNC, t_SYNC + 1007h] of the SYNC this controller sent
//     last (else `stale`), once (a second one in the same window: `repeated`); where the
//     encoder also maps the optional counter echo (2001h), the echo must equal the SYNC counter.
//
// Every frame read is either consumed, ignored (other devices' traffic the manager does not take:
// an encoder's alarm TPDO2, another client's SDO requests; counted in ignored()) or rejected with
// exactly one RejectReason (rejects()). Real-time: every method except the constructor is
// noexcept, allocation-free and bounded. Node order in node_status(): encoders boom, stick,
// bucket, then valves boom, stick, bucket.
#include <array>
#include <cstdint>

#include "exc/canopen/boot.hpp"
#include "exc/canopen/profiles/controller.hpp"
#include "exc/canopen/sdo.hpp"
#include "exc/canopen/sdo_pool.hpp"
#include "exc/hal/can_port.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/codec.hpp"
#include "exc/hal/joints.hpp"
#include "exc/hal/network.hpp"
#include "exc/hal/protocol.hpp"
#include "exc/hal/reject.hpp"

namespace exc::hal {

/// The latest accepted encoder sample of one joint.
struct EncoderSample {
  std::int32_t position_counts = 0;  ///< 6004h as a signed count, [-2^17, 2^17 - 1]
  std::uint32_t position_value = 0;  ///< 6004h as received [steps]
  /// The encoder reports an error: its latest EMCY carried an error code (e.g. 7300h sensor)
  /// that no error reset has cleared. Its position is not used meanwhile.
  bool alarm = false;
  std::uint8_t sync_counter = 0;  ///< the SYNC whose window it arrived in (0: none yet)
  std::int64_t timestamp_ns = 0;  ///< receive timestamp from the port
  bool fresh = false;             ///< arrived in the current SYNC's window
  [[nodiscard]] double position_rad() const noexcept { return counts_to_rad(position_counts); }
  /// Fresh and no error reported.
  [[nodiscard]] bool usable() const noexcept { return fresh && !alarm; }
};

/// What the controller knows of one remote node (encoder or valve).
struct NodeStatus {
  std::uint8_t node = 0;
  NmtState state = NmtState::BootUp;
  bool heard = false;                  ///< any heartbeat received
  std::int64_t last_heartbeat_ns = 0;  ///< receive time of the last one (controller clock)
  std::uint64_t boot_ups = 0;          ///< boot-up messages (state 0) received
  /// EMCY frames with an error code other than 0 since start: each one is an event, even when an
  /// error reset follows it within the same poll (the executive compares counts per cycle).
  std::uint64_t emergency_count = 0;
  std::uint16_t last_error_code = 0;  ///< code of the latest EMCY with an error (0: none yet)
  Emergency last_emergency{};         ///< the most recent EMCY (error code 0 = reset)
  bool in_error = false;              ///< last EMCY carried an error code other than 0
  /// The same for the errors other than the two reports of a missing controller
  /// (reports_controller_absence()): counted, the latest code, and pending until an error reset
  /// (0000h), so that such an error is not hidden behind an 8130h/8250h that follows it.
  std::uint64_t other_emergency_count = 0;
  std::uint16_t last_other_error_code = 0;
  bool other_error_pending = false;
};

/// Outcome of one poll().
struct PollResult {
  std::uint32_t frames = 0;    ///< frames read from the port
  std::uint32_t rejected = 0;  ///< of which rejected
  bool complete = false;       ///< all three encoder samples for the current SYNC are in
  bool port_down = false;      ///< the port reported Down
};

/// Where the CiA 302 boot of the six devices stands.
struct BootStatus {
  bool started = false;
  bool complete = false;   ///< every device checked, configured and read back
  bool failed = false;     ///< some device failed: `failure` says which, how, on what
  std::size_t device = 0;  ///< failed: the device (0..5, encoders then valves)
  exc::canopen::NodeBootReport failure{};
  std::int64_t started_ns = 0;
  std::int64_t completed_ns = 0;  ///< when it was last complete (0: not yet)
};

class ControllerBus {
 public:
  static constexpr std::size_t kRemoteNodeCount = kDeviceCount;
  /// Frames one service() or send_torque_demands() may write: the node's TPDOs, EMCY, SDO
  /// server responses, heartbeat, and the SDO clients' budget.
  static constexpr std::size_t kTransmitCapacity = 24;

  /// `plan` from make_network_plan() (configuration time: the constructor copies it and
  /// configures the manager's dictionary from it; it allocates nothing itself).
  ControllerBus(CanPort& port, const Clock& clock, const NetworkPlan& plan);
  /// The default network (the project's dictionaries).
  ControllerBus(CanPort& port, const Clock& clock);

  /// Configuration time: the manager's heartbeat producer time (its 1017h) [ns], rounded to ms
  /// (at least 1 ms).
  void set_heartbeat_period(std::int64_t period_ns) noexcept;

  /// Start a cycle: SYNC with the next counter (1..240 wrapping); marks every encoder sample not
  /// fresh and opens the window. The window's start is the clock's time just before the send.
  SendStatus send_sync() noexcept;
  /// Counter of the last SYNC sent (0 before the first).
  [[nodiscard]] std::uint8_t sync_counter() const noexcept { return sync_counter_; }
  /// Clock time the current SYNC window opened [ns].
  [[nodiscard]] std::int64_t sync_time_ns() const noexcept { return sync_ns_; }

  /// Receive and handle frames: wait up to `deadline_ns` (absolute, port clock) while the cycle is
  /// incomplete; once it is complete, read only what is already queued (no waiting). Stops after
  /// `max_frames` frames. SDO responses go to the clients, heartbeats and EMCY update the node
  /// table, PDOs go through the manager's PDO engine with the checks above.
  PollResult poll(std::int64_t deadline_ns, std::uint32_t max_frames = 64) noexcept;
  [[nodiscard]] bool cycle_complete() const noexcept;

  [[nodiscard]] const EncoderSample& encoder(Joint joint) const noexcept {
    return encoders_[index(joint)];
  }
  [[nodiscard]] const std::array<EncoderSample, kJointCount>& encoders() const noexcept {
    return encoders_;
  }
  /// Latest valve status TPDO per joint (6041h, 2103h; the command timeout from the valve's
  /// EMCY 8250h) and whether one was received.
  [[nodiscard]] const ValveStatus& valve_status(Joint joint) const noexcept {
    return valve_status_[index(joint)];
  }
  [[nodiscard]] bool valve_status_received(Joint joint) const noexcept {
    return valve_status_seen_[index(joint)];
  }
  /// Valve status TPDOs accepted from that valve since start (the executive compares per cycle).
  [[nodiscard]] std::uint64_t valve_status_count(Joint joint) const noexcept {
    return valve_status_count_[index(joint)];
  }

  /// Send the three demands (control word for `mode`, torque setpoint at the valve's 2101h
  /// scale) on the manager's TPDOs. Finite demands beyond a joint's limit are saturated to the
  /// limit (counted as value_out_of_range); a non-finite demand is refused (non_finite_value)
  /// and that joint is sent Hold with 0 N·m instead. Returns the first failed send status, else
  /// Ok. Before the first SYNC nothing is sent (Invalid).
  SendStatus send_torque_demands(const std::array<double, kJointCount>& torque_Nm,
                                 ValveMode mode) noexcept;
  /// Convenience: every valve to Hold with 0 N·m.
  SendStatus send_hold() noexcept;
  /// NMT command to the devices (node 0: all of them; the manager itself stays Operational).
  SendStatus send_nmt(NmtCommand command, std::uint8_t node = kAllNodes) noexcept;

  /// Start the CiA 302 boot of every device (again, if it ran before).
  void start_boot() noexcept;
  /// The boot's progress; see BootStatus.
  [[nodiscard]] BootStatus boot_status() const noexcept;
  [[nodiscard]] const exc::canopen::BootSequencer& boot() const noexcept { return boot_; }
  /// After the cycle's PDOs: the boot's next transfers, every SDO client's frames (at most
  /// NetworkPlan::sdo_frames_per_cycle_boot while the boot runs, sdo_frames_per_cycle after),
  /// and the manager node's heartbeat, EMCY and SDO server responses.
  SendStatus service() noexcept;
  /// The SDO clients (one per device): after the boot, any user may run transfers on them.
  [[nodiscard]] exc::canopen::SdoClientPool& sdo() noexcept { return pool_; }

  [[nodiscard]] const std::array<NodeStatus, kRemoteNodeCount>& node_status() const noexcept {
    return nodes_;
  }
  [[nodiscard]] const NodeStatus& encoder_node_status(Joint joint) const noexcept {
    return nodes_[index(joint)];
  }
  [[nodiscard]] const NodeStatus& valve_node_status(Joint joint) const noexcept {
    return nodes_[kJointCount + index(joint)];
  }
  /// now − last heartbeat of `node` [ns], kNeverSeen_ns if never heard or not a remote node.
  [[nodiscard]] std::int64_t heartbeat_age_ns(std::uint8_t node) const noexcept;

  [[nodiscard]] const RejectCounters& rejects() const noexcept { return rejects_; }
  [[nodiscard]] std::uint64_t frames_accepted() const noexcept { return accepted_; }
  /// Frames of the network the manager does not take (see above).
  [[nodiscard]] std::uint64_t frames_ignored() const noexcept { return ignored_; }
  [[nodiscard]] const NetworkPlan& plan() const noexcept { return plan_; }
  /// The manager's own node and dictionary (tests, tools).
  [[nodiscard]] exc::canopen::manager::Controller& manager() noexcept { return manager_; }
  [[nodiscard]] const exc::canopen::manager::Controller& manager() const noexcept {
    return manager_;
  }

 private:
  enum class Outcome : std::uint8_t { Accepted, Ignored, Rejected };
  void configure() noexcept;
  Outcome handle(const CanFrame& frame, RejectReason& reason) noexcept;
  RejectReason handle_rpdo(std::size_t k, const CanFrame& frame, std::int64_t at_ns) noexcept;
  RejectReason handle_emergency(const CanFrame& frame) noexcept;
  RejectReason handle_heartbeat(const CanFrame& frame, std::int64_t at_ns) noexcept;
  SendStatus transmit(std::size_t sdo_budget) noexcept;
  NodeStatus* find_node(std::uint8_t node) noexcept;

  CanPort& port_;
  const Clock& clock_;
  NetworkPlan plan_;
  exc::canopen::manager::Controller manager_;
  std::array<exc::canopen::SdoClient, kDeviceCount> clients_;
  exc::canopen::SdoClientPool pool_;
  exc::canopen::BootSequencer boot_;
  std::uint8_t sync_counter_ = 0;
  std::int64_t sync_ns_ = 0;
  std::array<EncoderSample, kJointCount> encoders_{};
  std::array<ValveStatus, kJointCount> valve_status_{};
  std::array<bool, kJointCount> valve_status_seen_{};
  std::array<std::uint64_t, kJointCount> valve_status_count_{};
  std::array<NodeStatus, kRemoteNodeCount> nodes_{};
  std::array<CanFrame, kTransmitCapacity> out_{};
  RejectCounters rejects_{};
  std::uint64_t accepted_ = 0;
  std::uint64_t ignored_ = 0;
};

}  // namespace exc::hal
