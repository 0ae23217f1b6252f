#pragma once
// The controller's (firmware's) side of the protocol on any CanPort: SYNC master, encoder
// consumer, valve producer, NMT master, heartbeat producer and consumer.
#include <array>
#include <cstdint>

#include "exc/hal/can_port.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/codec.hpp"
#include "exc/hal/joints.hpp"
#include "exc/hal/protocol.hpp"
#include "exc/hal/reject.hpp"

namespace exc::hal {

/// The latest accepted encoder sample of one joint.
struct EncoderSample {
  std::int32_t position_counts = 0;
  std::uint8_t status = 0;
  std::uint8_t sync_counter = 0;  ///< the SYNC it answered (0: none yet)
  std::int64_t timestamp_ns = 0;  ///< receive timestamp from the port
  bool fresh = false;             ///< answers the current SYNC
  [[nodiscard]] double position_rad() const noexcept { return counts_to_rad(position_counts); }
  /// Fresh, Valid set, Error clear.
  [[nodiscard]] bool usable() const noexcept {
    return fresh && (status & kEncoderStatusValid) != 0 && (status & kEncoderStatusError) == 0;
  }
};

/// What the controller knows of one remote node (encoder or valve).
struct NodeStatus {
  std::uint8_t node = 0;
  NmtState state = NmtState::BootUp;
  bool heard = false;                  ///< any heartbeat received
  std::int64_t last_heartbeat_ns = 0;  ///< controller clock when the last one was read
  std::uint64_t emergency_count = 0;   ///< EMCY frames with an error code other than 0
  Emergency last_emergency{};          ///< the most recent EMCY (error code 0 = reset)
  bool in_error = false;               ///< last EMCY carried an error code other than 0
};

/// Outcome of one poll().
struct PollResult {
  std::uint32_t frames = 0;    ///< frames read from the port
  std::uint32_t rejected = 0;  ///< of which rejected
  bool complete = false;       ///< all three encoder samples for the current SYNC are in
  bool port_down = false;      ///< the port reported Down
};

/// Firmware side. Real-time: every method except the constructor is noexcept and allocation-free.
/// Node order in node_status(): encoders boom, stick, bucket, then valves boom, stick, bucket.
class ControllerBus {
 public:
  static constexpr std::size_t kRemoteNodeCount = 2 * kJointCount;

  ControllerBus(CanPort& port, const Clock& clock) noexcept;

  /// Start a cycle: advance the SYNC counter (1..240 wrapping), send SYNC, mark all encoder samples
  /// not fresh.
  SendStatus send_sync() noexcept;
  /// Counter of the last SYNC sent (0 before the first).
  [[nodiscard]] std::uint8_t sync_counter() const noexcept { return sync_counter_; }

  /// Receive and decode frames: wait up to `deadline_ns` (absolute, port clock) while the cycle is
  /// incomplete; once it is complete, read only what is already queued (no waiting). Stops after
  /// `max_frames` frames. Encoder
  /// samples not answering the current SYNC are rejected (stale_counter), a second sample for the
  /// same SYNC too (repeated_counter). Heartbeats, EMCY and valve status update the node table.
  PollResult poll(std::int64_t deadline_ns, std::uint32_t max_frames = 64) noexcept;
  [[nodiscard]] bool cycle_complete() const noexcept;

  [[nodiscard]] const EncoderSample& encoder(Joint joint) const noexcept {
    return encoders_[index(joint)];
  }
  [[nodiscard]] const std::array<EncoderSample, kJointCount>& encoders() const noexcept {
    return encoders_;
  }
  /// Latest valve status TPDO per joint and whether one was received.
  [[nodiscard]] const ValveStatus& valve_status(Joint joint) const noexcept {
    return valve_status_[index(joint)];
  }
  [[nodiscard]] bool valve_status_received(Joint joint) const noexcept {
    return valve_status_seen_[index(joint)];
  }

  /// Send the three torque demands for the current SYNC with `mode`. Finite demands beyond a
  /// joint's limit are saturated to the limit (counted as value_out_of_range); a non-finite demand
  /// is refused (non_finite_value) and that joint is sent Hold with 0 N·m instead. Returns the
  /// first failed send status, else Ok. Before the first SYNC nothing is sent (Invalid).
  SendStatus send_torque_demands(const std::array<double, kJointCount>& torque_Nm,
                                 ValveMode mode) noexcept;
  /// Convenience: every valve to Hold with 0 N·m.
  SendStatus send_hold() noexcept;
  SendStatus send_nmt(NmtCommand command, std::uint8_t node = kAllNodes) noexcept;
  /// The controller's own heartbeat (0x701).
  SendStatus send_heartbeat(NmtState state) noexcept;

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

 private:
  RejectReason handle(const CanFrame& frame) noexcept;
  RejectReason handle_encoder(const CanFrame& frame) noexcept;
  NodeStatus* find_node(std::uint8_t node) noexcept;

  CanPort& port_;
  const Clock& clock_;
  std::uint8_t sync_counter_ = 0;
  std::array<EncoderSample, kJointCount> encoders_{};
  std::array<ValveStatus, kJointCount> valve_status_{};
  std::array<bool, kJointCount> valve_status_seen_{};
  std::array<NodeStatus, kRemoteNodeCount> nodes_{};
  RejectCounters rejects_{};
  std::uint64_t accepted_ = 0;
};

}  // namespace exc::hal
