#include "exc/hal/plant_bus.hpp"

#include <cmath>

namespace exc::hal {

PlantBus::PlantBus(CanPort& port, const Clock& clock, const PlantBusConfig& config) noexcept
    : port_(port), clock_(clock), config_(config) {
  if (config_.heartbeat_period_ns <= 0) {
    config_.heartbeat_period_ns = 100'000'000;
  }
  if (config_.valve_status_every_syncs == 0) {
    config_.valve_status_every_syncs = 1;
  }
  encoder_state_.fill(NmtState::BootUp);
  valve_state_.fill(NmtState::BootUp);
}

void PlantBus::set_positions(const std::array<double, kJointCount>& position_rad) noexcept {
  for (std::size_t i = 0; i < kJointCount; ++i) {
    position_finite_[i] = std::isfinite(position_rad[i]);
    counts_[i] = rad_to_counts(position_rad[i]);
  }
}

void PlantBus::set_encoder_status(Joint joint, std::uint8_t status) noexcept {
  const auto cleaned = static_cast<std::uint8_t>(status & ~kEncoderStatusReserved);
  const bool was_error = (encoder_status_[index(joint)] & kEncoderStatusError) != 0;
  const bool is_error = (cleaned & kEncoderStatusError) != 0;
  encoder_status_[index(joint)] = cleaned;
  if (was_error != is_error) {  // a sensor fault and its clearing are announced by EMCY
    (void)send_emergency(encoder_node(joint), is_error ? kEmcySensor : kEmcyNoError,
                         is_error ? kErrorRegisterGeneric : 0);
  }
}

void PlantBus::set_encoder_silent(Joint joint, bool silent) noexcept {
  encoder_silent_[index(joint)] = silent;
}

void PlantBus::set_valve_fault(Joint joint, bool fault) noexcept {
  ValveCommand& valve = valves_[index(joint)];
  if (valve.fault == fault) {
    return;
  }
  valve.fault = fault;
  status_dirty_[index(joint)] = true;
  (void)send_emergency(valve_node(joint), fault ? kEmcyDeviceHardware : kEmcyNoError,
                       fault ? kErrorRegisterGeneric : 0);
  update_valves(clock_.now_ns());
}

PlantPollResult PlantBus::poll(std::int64_t deadline_ns, std::uint32_t max_frames) noexcept {
  PlantPollResult result;
  if (!booted_) {
    boot();
  }
  while (result.frames < max_frames) {
    CanFrame frame;
    const ReceiveStatus status = port_.receive(frame, deadline_ns);
    if (status == ReceiveStatus::Down) {
      result.port_down = true;
      break;
    }
    if (status == ReceiveStatus::Timeout) {
      break;
    }
    ++result.frames;
    const RejectReason reason = handle(frame, result);
    if (reason != RejectReason::None) {
      rejects_.count(reason);
      ++result.rejected;
    }
  }
  const std::int64_t now_ns = clock_.now_ns();
  update_valves(now_ns);
  run_heartbeats(now_ns);
  return result;
}

void PlantBus::boot() noexcept {
  booted_ = true;
  const std::int64_t now_ns = clock_.now_ns();
  const NmtState initial =
      config_.start_operational ? NmtState::Operational : NmtState::PreOperational;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    (void)port_.send(encode(Heartbeat{kEncoderNodes[i], NmtState::BootUp}).value);
    (void)port_.send(encode(Heartbeat{kValveNodes[i], NmtState::BootUp}).value);
    encoder_state_[i] = initial;
    valve_state_[i] = initial;
    timeout_start_ns_[i] = now_ns;
  }
  for (std::size_t slot = 0; slot < kNodeCount; ++slot) {
    next_heartbeat_ns_[slot] = now_ns + config_.heartbeat_period_ns *
                                            static_cast<std::int64_t>(slot + 1) /
                                            static_cast<std::int64_t>(kNodeCount);
  }
}

RejectReason PlantBus::handle(const CanFrame& frame, PlantPollResult& result) noexcept {
  const auto cls = classify(frame);
  if (!cls.ok()) {
    return cls.reason;
  }
  switch (cls.value.type) {
    case MessageType::Sync: {
      const RejectReason reason = handle_sync(frame);
      if (reason == RejectReason::None) {
        ++result.syncs;
      }
      return reason;
    }
    case MessageType::ValveDemand:
      return handle_demand(frame);
    case MessageType::Nmt: {
      const auto decoded = decode_nmt(frame);
      if (decoded.ok()) {
        handle_nmt(decoded.value);
      }
      return decoded.reason;
    }
    case MessageType::Heartbeat: {
      const auto decoded = decode_heartbeat(frame);
      if (!decoded.ok()) {
        return decoded.reason;
      }
      if (decoded.value.node != kControllerNode) {
        return RejectReason::UnexpectedId;  // another device claims one of our node ids
      }
      controller_heard_ = true;
      controller_heartbeat_ns_ = clock_.now_ns();
      controller_state_ = decoded.value.state;
      return RejectReason::None;
    }
    case MessageType::Emergency:
      // Only the controller's EMCY can legitimately reach us.
      if (cls.value.node != kControllerNode) {
        return RejectReason::UnexpectedId;
      }
      return decode_emergency(frame).reason;
    case MessageType::EncoderPosition:
    case MessageType::ValveStatus:
      return RejectReason::UnexpectedId;  // we are the only source of these
  }
  return RejectReason::UnknownId;
}

RejectReason PlantBus::handle_sync(const CanFrame& frame) noexcept {
  const auto decoded = decode_sync(frame);
  if (!decoded.ok()) {
    return decoded.reason;
  }
  const std::uint8_t counter = decoded.value.counter;
  if (counter == last_sync_) {
    return RejectReason::RepeatedCounter;
  }
  last_sync_ = counter;
  ++syncs_answered_;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    if (encoder_state_[i] != NmtState::Operational || encoder_silent_[i]) {
      continue;
    }
    EncoderPosition position{static_cast<Joint>(i), counts_[i], encoder_status_[i], counter};
    if (!position_finite_[i]) {
      position.position_counts = 0;
      position.status = kEncoderStatusError;
    }
    const auto encoded = encode(position);
    if (encoded.ok()) {
      (void)port_.send(encoded.value);
    }
  }
  update_valves(clock_.now_ns());
  for (std::size_t i = 0; i < kJointCount; ++i) {
    if (valve_state_[i] != NmtState::Operational) {
      continue;
    }
    const bool periodic =
        counter % config_.valve_status_every_syncs == (i + 1) % config_.valve_status_every_syncs;
    if (periodic || status_dirty_[i]) {
      send_valve_status(i);
    }
  }
  return RejectReason::None;
}

RejectReason PlantBus::handle_demand(const CanFrame& frame) noexcept {
  const auto decoded = decode_valve_demand(frame);
  if (!decoded.ok()) {
    return decoded.reason;
  }
  const std::size_t i = index(decoded.value.joint);
  if (valve_state_[i] != NmtState::Operational) {
    return RejectReason::NotOperational;
  }
  ValveCommand& valve = valves_[i];
  if (decoded.value.sync_counter != last_sync_) {
    return RejectReason::StaleCounter;
  }
  if (valve.received && valve.sync_counter == decoded.value.sync_counter) {
    return RejectReason::RepeatedCounter;
  }
  const std::int64_t now_ns = clock_.now_ns();
  valve.torque_Nm = decoded.value.torque_Nm;
  valve.demanded_mode = decoded.value.mode;
  valve.sync_counter = decoded.value.sync_counter;
  valve.received_ns = now_ns;
  valve.received = true;
  timeout_start_ns_[i] = now_ns;
  update_valves(now_ns);
  return RejectReason::None;
}

void PlantBus::handle_nmt(const NmtMessage& message) noexcept {
  // Commands for other nodes (the controller itself, nodes not emulated here) are not ours.
  for (std::size_t i = 0; i < kJointCount; ++i) {
    if (message.node == kAllNodes || message.node == kEncoderNodes[i]) {
      apply_nmt(encoder_state_[i], message.command, kEncoderNodes[i], false, i);
    }
    if (message.node == kAllNodes || message.node == kValveNodes[i]) {
      apply_nmt(valve_state_[i], message.command, kValveNodes[i], true, i);
    }
  }
}

void PlantBus::apply_nmt(NmtState& state, NmtCommand command, std::uint8_t node, bool is_valve,
                         std::size_t joint) noexcept {
  const NmtState before = state;
  switch (command) {
    case NmtCommand::Start:
      state = NmtState::Operational;
      break;
    case NmtCommand::Stop:
      state = NmtState::Stopped;
      break;
    case NmtCommand::EnterPreOperational:
      state = NmtState::PreOperational;
      break;
    case NmtCommand::ResetNode:
    case NmtCommand::ResetCommunication:
      (void)port_.send(encode(Heartbeat{node, NmtState::BootUp}).value);
      state = NmtState::PreOperational;
      if (is_valve) {
        valves_[joint] = ValveCommand{};
      }
      break;
  }
  if (is_valve && state == NmtState::Operational && before != NmtState::Operational) {
    timeout_start_ns_[joint] = clock_.now_ns();
    valves_[joint].command_timeout = false;
    // A demand from before the valve left Operational is history: hold until a fresh one arrives.
    valves_[joint].received = false;
    valves_[joint].demanded_mode = ValveMode::Hold;
    valves_[joint].torque_Nm = 0.0;
  }
  if (is_valve && state != before) {
    status_dirty_[joint] = true;
  }
}

void PlantBus::update_valves(std::int64_t now_ns) noexcept {
  const bool controller_lost =
      config_.controller_heartbeat_timeout_ns > 0 && controller_heard_ &&
      now_ns - controller_heartbeat_ns_ > config_.controller_heartbeat_timeout_ns;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    ValveCommand& valve = valves_[i];
    const bool operational = valve_state_[i] == NmtState::Operational;
    const bool timed_out =
        operational && now_ns - timeout_start_ns_[i] > config_.command_timeout_ns;
    if (timed_out != valve.command_timeout) {
      valve.command_timeout = timed_out;
      status_dirty_[i] = true;
      (void)send_emergency(kValveNodes[i], timed_out ? kEmcyRpdoTimeout : kEmcyNoError,
                           timed_out ? kErrorRegisterCommunication : 0);
    }
    ValveMode mode = valve.received ? valve.demanded_mode : ValveMode::Hold;
    if (!operational || timed_out || valve.fault || controller_lost) {
      mode = ValveMode::Hold;
    }
    if (mode != valve.mode) {
      valve.mode = mode;
      status_dirty_[i] = true;
    }
  }
}

void PlantBus::send_valve_status(std::size_t joint) noexcept {
  const ValveCommand& valve = valves_[joint];
  const auto encoded = encode(ValveStatus{static_cast<Joint>(joint), valve.mode,
                                          valve.command_timeout, valve.fault, valve.sync_counter});
  if (encoded.ok()) {
    (void)port_.send(encoded.value);
  }
  status_dirty_[joint] = false;
}

NmtState PlantBus::node_state(std::size_t slot) const noexcept {
  return slot < kJointCount ? encoder_state_[slot] : valve_state_[slot - kJointCount];
}

void PlantBus::run_heartbeats(std::int64_t now_ns) noexcept {
  for (std::size_t slot = 0; slot < kNodeCount; ++slot) {
    if (now_ns < next_heartbeat_ns_[slot]) {
      continue;
    }
    const std::uint8_t node =
        slot < kJointCount ? kEncoderNodes[slot] : kValveNodes[slot - kJointCount];
    (void)port_.send(encode(Heartbeat{node, node_state(slot)}).value);
    next_heartbeat_ns_[slot] += config_.heartbeat_period_ns;
    if (next_heartbeat_ns_[slot] <= now_ns) {  // fell behind: no burst of catch-up heartbeats
      next_heartbeat_ns_[slot] = now_ns + config_.heartbeat_period_ns;
    }
  }
}

std::int64_t PlantBus::demand_age_ns(Joint joint) const noexcept {
  const ValveCommand& valve = valves_[index(joint)];
  return valve.received ? clock_.now_ns() - valve.received_ns : kNeverSeen_ns;
}

std::int64_t PlantBus::controller_heartbeat_age_ns() const noexcept {
  return controller_heard_ ? clock_.now_ns() - controller_heartbeat_ns_ : kNeverSeen_ns;
}

SendStatus PlantBus::send_emergency(std::uint8_t node, std::uint16_t error_code,
                                    std::uint8_t error_register) noexcept {
  if (node == kControllerNode || !is_known_node(node)) {
    return SendStatus::Invalid;
  }
  Emergency emergency;
  emergency.node = node;
  emergency.error_code = error_code;
  emergency.error_register = error_register;
  return port_.send(encode(emergency).value);
}

}  // namespace exc::hal
