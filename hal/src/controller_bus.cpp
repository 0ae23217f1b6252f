#include "exc/hal/controller_bus.hpp"

#include <algorithm>
#include <cmath>

namespace exc::hal {

ControllerBus::ControllerBus(CanPort& port, const Clock& clock) noexcept
    : port_(port), clock_(clock) {
  for (std::size_t i = 0; i < kJointCount; ++i) {
    nodes_[i].node = kEncoderNodes[i];
    nodes_[kJointCount + i].node = kValveNodes[i];
    valve_status_[i].joint = static_cast<Joint>(i);
  }
}

SendStatus ControllerBus::send_sync() noexcept {
  sync_counter_ = next_sync_counter(sync_counter_);
  for (auto& sample : encoders_) {
    sample.fresh = false;
  }
  const auto frame = encode(SyncMessage{sync_counter_});
  return port_.send(frame.value);
}

bool ControllerBus::cycle_complete() const noexcept {
  return std::all_of(encoders_.begin(), encoders_.end(),
                     [](const EncoderSample& sample) { return sample.fresh; });
}

PollResult ControllerBus::poll(std::int64_t deadline_ns, std::uint32_t max_frames) noexcept {
  PollResult result;
  while (result.frames < max_frames) {
    // Once the cycle is complete, only take what is already queued: never wait for more.
    CanFrame frame;
    const ReceiveStatus status = port_.receive(frame, cycle_complete() ? 0 : deadline_ns);
    if (status == ReceiveStatus::Down) {
      result.port_down = true;
      break;
    }
    if (status == ReceiveStatus::Timeout) {
      break;
    }
    ++result.frames;
    const RejectReason reason = handle(frame);
    if (reason != RejectReason::None) {
      rejects_.count(reason);
      ++result.rejected;
    } else {
      ++accepted_;
    }
  }
  result.complete = cycle_complete();
  return result;
}

RejectReason ControllerBus::handle(const CanFrame& frame) noexcept {
  const auto cls = classify(frame);
  if (!cls.ok()) {
    return cls.reason;
  }
  switch (cls.value.type) {
    case MessageType::EncoderPosition:
      return handle_encoder(frame);
    case MessageType::ValveStatus: {
      const auto decoded = decode_valve_status(frame);
      if (decoded.ok()) {
        valve_status_[index(decoded.value.joint)] = decoded.value;
        valve_status_seen_[index(decoded.value.joint)] = true;
      }
      return decoded.reason;
    }
    case MessageType::Heartbeat: {
      const auto decoded = decode_heartbeat(frame);
      if (!decoded.ok()) {
        return decoded.reason;
      }
      NodeStatus* node = find_node(decoded.value.node);
      if (node == nullptr) {
        return RejectReason::UnexpectedId;  // our own id: another controller on the bus
      }
      node->state = decoded.value.state;
      node->heard = true;
      node->last_heartbeat_ns = clock_.now_ns();  // our clock: port timestamps may be 0
      return RejectReason::None;
    }
    case MessageType::Emergency: {
      const auto decoded = decode_emergency(frame);
      if (!decoded.ok()) {
        return decoded.reason;
      }
      NodeStatus* node = find_node(decoded.value.node);
      if (node == nullptr) {
        return RejectReason::UnexpectedId;
      }
      node->last_emergency = decoded.value;
      node->in_error = decoded.value.error_code != kEmcyNoError;
      if (node->in_error) {
        ++node->emergency_count;
      }
      return RejectReason::None;
    }
    case MessageType::Nmt:
    case MessageType::Sync:
    case MessageType::ValveDemand:
      return RejectReason::UnexpectedId;  // only this controller sends these
  }
  return RejectReason::UnknownId;
}

RejectReason ControllerBus::handle_encoder(const CanFrame& frame) noexcept {
  const auto decoded = decode_encoder_position(frame);
  if (!decoded.ok()) {
    return decoded.reason;
  }
  EncoderSample& sample = encoders_[index(decoded.value.joint)];
  if (decoded.value.sync_counter != sync_counter_) {
    return RejectReason::StaleCounter;
  }
  if (sample.fresh) {
    return RejectReason::RepeatedCounter;
  }
  sample.position_counts = decoded.value.position_counts;
  sample.status = decoded.value.status;
  sample.sync_counter = decoded.value.sync_counter;
  sample.timestamp_ns = frame.timestamp_ns;
  sample.fresh = true;
  return RejectReason::None;
}

SendStatus ControllerBus::send_torque_demands(const std::array<double, kJointCount>& torque_Nm,
                                              ValveMode mode) noexcept {
  if (!is_valid_sync_counter(sync_counter_)) {
    return SendStatus::Invalid;
  }
  SendStatus first_failure = SendStatus::Ok;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    const auto joint = static_cast<Joint>(i);
    ValveDemand demand{joint, torque_Nm[i], mode, sync_counter_};
    if (!std::isfinite(demand.torque_Nm)) {
      rejects_.count(RejectReason::NonFiniteValue);
      demand.torque_Nm = 0.0;
      demand.mode = ValveMode::Hold;
    } else if (std::abs(demand.torque_Nm) > kTorqueLimits_Nm[i]) {
      rejects_.count(RejectReason::ValueOutOfRange);
      demand.torque_Nm = std::copysign(kTorqueLimits_Nm[i], demand.torque_Nm);
    }
    auto frame = encode(demand);
    if (!frame.ok()) {  // mode outside the enum: hold instead
      rejects_.count(frame.reason);
      frame = encode(ValveDemand{joint, 0.0, ValveMode::Hold, sync_counter_});
    }
    const SendStatus status = port_.send(frame.value);
    if (status != SendStatus::Ok && first_failure == SendStatus::Ok) {
      first_failure = status;
    }
  }
  return first_failure;
}

SendStatus ControllerBus::send_hold() noexcept {
  return send_torque_demands({0.0, 0.0, 0.0}, ValveMode::Hold);
}

SendStatus ControllerBus::send_nmt(NmtCommand command, std::uint8_t node) noexcept {
  const auto frame = encode(NmtMessage{command, node});
  if (!frame.ok()) {
    return SendStatus::Invalid;
  }
  return port_.send(frame.value);
}

SendStatus ControllerBus::send_heartbeat(NmtState state) noexcept {
  const auto frame = encode(Heartbeat{kControllerNode, state});
  if (!frame.ok()) {
    return SendStatus::Invalid;
  }
  return port_.send(frame.value);
}

std::int64_t ControllerBus::heartbeat_age_ns(std::uint8_t node) const noexcept {
  for (const NodeStatus& status : nodes_) {
    if (status.node == node) {
      return status.heard ? clock_.now_ns() - status.last_heartbeat_ns : kNeverSeen_ns;
    }
  }
  return kNeverSeen_ns;
}

NodeStatus* ControllerBus::find_node(std::uint8_t node) noexcept {
  for (NodeStatus& status : nodes_) {
    if (status.node == node) {
      return &status;
    }
  }
  return nullptr;
}

}  // namespace exc::hal
