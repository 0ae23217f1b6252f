#include "exc/hal/controller_bus.hpp"

#include <algorithm>
#include <cmath>

#include "exc/canopen/emcy.hpp"
#include "exc/canopen/nmt.hpp"
#include "exc/canopen/sync.hpp"

namespace exc::hal {
namespace {

namespace co = exc::canopen;

co::SdoClientConfig client_config(const NetworkPlan& plan, std::size_t k) noexcept {
  co::SdoClientConfig config;
  config.server_node = device_node(k);
  config.timeout_ns = std::int64_t{plan.sdo_timeout_ms} * 1'000'000;
  return config;
}

std::array<co::SdoClient, kDeviceCount> make_clients(const NetworkPlan& plan) noexcept {
  return {co::SdoClient(client_config(plan, 0)), co::SdoClient(client_config(plan, 1)),
          co::SdoClient(client_config(plan, 2)), co::SdoClient(client_config(plan, 3)),
          co::SdoClient(client_config(plan, 4)), co::SdoClient(client_config(plan, 5))};
}

co::BootConfig boot_config(const NetworkPlan& plan) noexcept {
  co::BootConfig config;
  config.boot_time_ns = std::int64_t{plan.boot_time_ms} * 1'000'000;
  config.sdo_retries = plan.sdo_retries;
  return config;
}

void set_pdo(co::PdoCommunication& comm, co::PdoMapping& map, const co::BootPdo& pdo) noexcept {
  comm.cob_id = pdo.cob_id;
  comm.transmission_type = pdo.transmission_type;
  comm.inhibit_time_100us = pdo.inhibit_time_100us;
  comm.event_timer_ms = pdo.event_timer_ms;
  comm.sync_start = pdo.sync_start;
  map.count = pdo.count;
  map.entries = pdo.mapping;
}

}  // namespace

ControllerBus::ControllerBus(CanPort& port, const Clock& clock, const NetworkPlan& plan)
    : port_(port),
      clock_(clock),
      plan_(plan),
      manager_(kControllerNode),
      clients_(make_clients(plan_)),
      pool_(clients_),
      boot_(plan_.nodes, pool_, boot_config(plan_)) {
  for (std::size_t k = 0; k < kRemoteNodeCount; ++k) {
    nodes_[k].node = device_node(k);
  }
  for (std::size_t j = 0; j < kJointCount; ++j) {
    valve_status_[j].joint = static_cast<Joint>(j);
  }
  configure();
}

ControllerBus::ControllerBus(CanPort& port, const Clock& clock)
    : ControllerBus(port, clock, default_network_plan()) {}

void ControllerBus::configure() noexcept {
  co::manager::ControllerStorage& s = manager_.storage();
  co::CommunicationStorage& comm = s.comm;
  // The manager's PDOs mirror the devices' (NetworkPlan::manager), event-driven both ways.
  for (std::size_t k = 0; k < kRemoteNodeCount; ++k) {
    set_pdo(comm.rpdo_communication[k], comm.rpdo_mapping[k], plan_.manager.rpdo[k]);
  }
  for (std::size_t j = 0; j < kJointCount; ++j) {
    set_pdo(comm.tpdo_communication[j], comm.tpdo_mapping[j], plan_.manager.tpdo[j]);
  }
  comm.synchronous_window_length_us = plan_.sync_window_us;
  // What the boot expects, in the CiA 302 objects (readable by SDO from a tool).
  for (std::size_t k = 0; k < kRemoteNodeCount; ++k) {
    const std::size_t n = device_node(k) - 1U;
    const co::DeviceIdentity& id = plan_.nodes[k].expected;
    s.app.expected_device_type[n] = id.device_type;
    s.app.expected_vendor_id[n] = id.vendor_id;
    s.app.expected_product_code[n] = id.product_code;
    s.app.expected_revision_number[n] = id.revision_number;
  }
  s.app.boot_time_ms = plan_.boot_time_ms;
  co::Node& node = manager_.node();
  node.set_sync_timed_by_application(true);
  const std::int64_t now_ns = clock_.now_ns();
  node.boot(now_ns);
  // The manager exchanges PDOs from the start: its own NMT state is Operational (CiA 302 1F80h
  // bit 2 clear: it starts itself). Its TPDOs are the valves' demands, its RPDOs the devices'.
  node.on_frame(co::make_nmt_command(co::NmtCommand::Start, kControllerNode), now_ns);
}

void ControllerBus::set_heartbeat_period(std::int64_t period_ns) noexcept {
  const std::int64_t ms = std::clamp<std::int64_t>((period_ns + 500'000) / 1'000'000, 1, 65535);
  manager_.storage().comm.heartbeat_producer_ms = static_cast<std::uint16_t>(ms);
}

SendStatus ControllerBus::send_sync() noexcept {
  for (auto& sample : encoders_) {
    sample.fresh = false;
  }
  sync_ns_ = clock_.now_ns();
  std::array<CanFrame, 1> frame{};
  if (manager_.node().produce_sync(sync_ns_, frame) == 0) {
    return SendStatus::Invalid;
  }
  sync_counter_ = manager_.node().sync_producer().counter();
  return port_.send(frame[0]);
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
    RejectReason reason = RejectReason::None;
    switch (handle(frame, reason)) {
      case Outcome::Accepted:
        ++accepted_;
        break;
      case Outcome::Ignored:
        ++ignored_;
        break;
      case Outcome::Rejected:
        rejects_.count(reason);
        ++result.rejected;
        break;
    }
  }
  result.complete = cycle_complete();
  return result;
}

ControllerBus::Outcome ControllerBus::handle(const CanFrame& frame, RejectReason& reason) noexcept {
  const auto reject = [&reason](RejectReason why) {
    reason = why;
    return Outcome::Rejected;
  };
  if (frame.error()) {
    return reject(RejectReason::ErrorFrame);
  }
  if (frame.extended()) {
    return reject(RejectReason::ExtendedId);
  }
  if (frame.remote()) {
    return reject(RejectReason::RemoteFrame);
  }
  const std::int64_t now_ns = clock_.now_ns();
  const std::int64_t at_ns = frame.timestamp_ns != 0 ? frame.timestamp_ns : now_ns;
  const std::uint32_t id = frame.id;
  const auto node = static_cast<std::uint8_t>(id & 0x7FU);
  const std::uint32_t function = id & 0x780U;
  // Process data: the manager's RPDOs (as configured), and its own TPDOs' identifiers.
  const co::CommunicationStorage& comm = manager_.storage().comm;
  for (std::size_t k = 0; k < kRemoteNodeCount; ++k) {
    const co::PdoCommunication& c = comm.rpdo_communication[k];
    if ((c.cob_id & co::kCobIdInvalid) == 0 && (c.cob_id & co::kCanIdMask) == id) {
      const RejectReason why = handle_rpdo(k, frame, at_ns);
      return why == RejectReason::None ? Outcome::Accepted : reject(why);
    }
  }
  for (std::size_t j = 0; j < kJointCount; ++j) {
    if ((comm.tpdo_communication[j].cob_id & co::kCanIdMask) == id) {
      return reject(RejectReason::UnexpectedId);  // only this controller sends the demands
    }
  }
  if (id == kNmtId || id == kSyncId) {
    return reject(RejectReason::UnexpectedId);  // only this controller is NMT master and SYNC
  }
  if (function == kEmergencyBaseId) {
    const RejectReason why = handle_emergency(frame);
    return why == RejectReason::None ? Outcome::Accepted : reject(why);
  }
  if (function == kHeartbeatBaseId) {
    const RejectReason why = handle_heartbeat(frame, at_ns);
    return why == RejectReason::None ? Outcome::Accepted : reject(why);
  }
  if (function == kSdoResponseBaseId && is_device_node(node)) {
    if (frame.dlc != kSdoDlc) {
      (void)pool_.on_frame(frame, at_ns);  // counted as malformed by the client too
      return reject(RejectReason::WrongDlc);
    }
    const co::SdoClient* client = pool_.client(node);
    const bool expected = client != nullptr && client->busy();
    (void)pool_.on_frame(frame, at_ns);
    return expected ? Outcome::Accepted : reject(RejectReason::UnexpectedId);
  }
  if (id == kSdoRequestBaseId + kControllerNode) {
    if (frame.dlc != kSdoDlc) {
      return reject(RejectReason::WrongDlc);
    }
    manager_.node().on_frame(frame, at_ns);  // a tool reading or writing the manager
    return Outcome::Accepted;
  }
  if (id == kSdoResponseBaseId + kControllerNode) {
    return reject(RejectReason::UnexpectedId);  // our own server's identifier from elsewhere
  }
  if ((function == kSdoRequestBaseId && is_device_node(node)) ||
      (function == kTpdo2BaseId && node >= kEncoderNodes[0] && node <= kEncoderNodes[2])) {
    return Outcome::Ignored;  // another client's SDO; an encoder's alarm TPDO2
  }
  return reject(RejectReason::UnknownId);
}

RejectReason ControllerBus::handle_rpdo(std::size_t k, const CanFrame& frame,
                                        std::int64_t at_ns) noexcept {
  co::PdoEngine& pdo = manager_.node().pdo();
  if (frame.dlc != pdo.mapped_bytes(k, true)) {
    return RejectReason::WrongDlc;
  }
  if (!pdo.accepts(k, std::span<const std::uint8_t>(frame.data.data(), frame.dlc))) {
    return RejectReason::ValueOutOfRange;  // a value beyond its object's limits (6004h: 2^18)
  }
  const bool encoder = k < kJointCount;
  if (encoder) {
    if (sync_counter_ == 0 || !co::within_sync_window(sync_ns_, at_ns, plan_.sync_window_us)) {
      return RejectReason::Stale;
    }
    if (encoders_[k].fresh) {
      return RejectReason::Repeated;
    }
  }
  const std::uint64_t refused_before = pdo.counters().rpdo_out_of_range +
                                       pdo.counters().mapping_errors +
                                       pdo.counters().rpdo_not_operational;
  (void)pdo.on_frame(frame, at_ns, true);
  const std::uint64_t refused_after = pdo.counters().rpdo_out_of_range +
                                      pdo.counters().mapping_errors +
                                      pdo.counters().rpdo_not_operational;
  if (refused_after != refused_before) {
    return RejectReason::ValueOutOfRange;
  }
  const co::manager::ManagerObjects& app = manager_.storage().app;
  if (encoder) {
    if (plan_.manager.encoder_echo[k] && app.encoder_sync_echo[k] != sync_counter_) {
      return RejectReason::Stale;  // the optional echo names another SYNC
    }
    EncoderSample& sample = encoders_[k];
    sample.position_value = app.encoder_position[k];
    sample.position_counts = position_value_to_counts(sample.position_value);
    sample.alarm = nodes_[k].in_error;
    sample.sync_counter = sync_counter_;
    sample.timestamp_ns = at_ns;
    sample.fresh = true;
    return RejectReason::None;
  }
  const std::size_t j = k - kJointCount;
  const ValveStatusWord word = decode_status_word(app.valve_status_word[j]);
  ValveStatus& status = valve_status_[j];
  status.status_word = app.valve_status_word[j];
  status.mode = word.mode;
  status.fault = word.fault;
  const NodeStatus& node = nodes_[k];
  status.command_timeout = node.in_error && node.last_error_code == kEmcyRpdoTimeout;
  status.torque_actual_Nm =
      static_cast<double>(app.valve_torque_actual[j]) * plan_.torque_scale_Nm_per_lsb[j];
  valve_status_seen_[j] = true;
  ++valve_status_count_[j];
  return RejectReason::None;
}

RejectReason ControllerBus::handle_emergency(const CanFrame& frame) noexcept {
  const auto node_id = static_cast<std::uint8_t>(frame.id & 0x7FU);
  if (node_id == kControllerNode) {
    return RejectReason::UnexpectedId;  // our own EMCY identifier from elsewhere
  }
  NodeStatus* node = find_node(node_id);
  if (node == nullptr) {
    return RejectReason::UnknownId;
  }
  if (frame.dlc != kEmergencyDlc) {
    return RejectReason::WrongDlc;
  }
  Emergency emergency;
  emergency.node = node_id;
  emergency.error_code = static_cast<std::uint16_t>(frame.data[0] | (frame.data[1] << 8U));
  emergency.error_register = frame.data[2];
  for (std::size_t i = 0; i < emergency.manufacturer.size(); ++i) {
    emergency.manufacturer[i] = frame.data[3 + i];
  }
  node->last_emergency = emergency;
  node->in_error = emergency.error_code != kEmcyNoError;
  if (node->in_error) {
    ++node->emergency_count;
    node->last_error_code = emergency.error_code;
    if (!reports_controller_absence(emergency.error_code)) {
      ++node->other_emergency_count;
      node->last_other_error_code = emergency.error_code;
      node->other_error_pending = true;
    }
  } else {
    node->other_error_pending = false;
  }
  // The valve's view follows its EMCY state at once (the next status TPDO would be up to ten
  // cycles later): the command timeout is its RPDO deadline's EMCY 8250h.
  for (std::size_t j = 0; j < kJointCount; ++j) {
    if (kValveNodes[j] == node_id) {
      valve_status_[j].command_timeout =
          node->in_error && node->last_error_code == kEmcyRpdoTimeout;
    }
    if (kEncoderNodes[j] == node_id) {
      encoders_[j].alarm = node->in_error;
    }
  }
  return RejectReason::None;
}

RejectReason ControllerBus::handle_heartbeat(const CanFrame& frame, std::int64_t at_ns) noexcept {
  const auto node_id = static_cast<std::uint8_t>(frame.id & 0x7FU);
  if (node_id == kControllerNode) {
    return RejectReason::UnexpectedId;  // another controller on the bus
  }
  NodeStatus* node = find_node(node_id);
  if (node == nullptr) {
    return RejectReason::UnknownId;
  }
  if (frame.dlc != kHeartbeatDlc) {
    return RejectReason::WrongDlc;
  }
  const std::optional<co::NmtState> state = co::to_nmt_state(frame.data[0]);
  if (!state) {
    return RejectReason::ValueOutOfRange;
  }
  node->state = static_cast<NmtState>(*state);
  node->heard = true;
  node->last_heartbeat_ns = at_ns;
  manager_.node().on_frame(frame, at_ns);  // the manager's heartbeat consumer (1016h)
  if (*state == co::NmtState::Initialising) {
    ++node->boot_ups;
    // The device was reset: what the boot wrote is gone. Boot it again (CiA 302).
    if (boot_.started()) {
      (void)boot_.restart(node_id, at_ns);
    }
  }
  return RejectReason::None;
}

SendStatus ControllerBus::send_torque_demands(const std::array<double, kJointCount>& torque_Nm,
                                              ValveMode mode) noexcept {
  if (!is_valid_sync_counter(sync_counter_)) {
    return SendStatus::Invalid;
  }
  co::manager::ManagerObjects& app = manager_.storage().app;
  const bool known_mode =
      mode == ValveMode::Disabled || mode == ValveMode::Hold || mode == ValveMode::Active;
  for (std::size_t j = 0; j < kJointCount; ++j) {
    double torque = torque_Nm[j];
    ValveMode joint_mode = known_mode ? mode : ValveMode::Hold;
    if (!known_mode) {
      rejects_.count(RejectReason::ValueOutOfRange);
      torque = 0.0;
    } else if (!std::isfinite(torque)) {
      rejects_.count(RejectReason::NonFiniteValue);
      torque = 0.0;
      joint_mode = ValveMode::Hold;
    } else if (std::abs(torque) > kTorqueLimits_Nm[j]) {
      rejects_.count(RejectReason::ValueOutOfRange);
      torque = std::copysign(kTorqueLimits_Nm[j], torque);
    }
    const double raw =
        std::clamp(std::round(torque / plan_.torque_scale_Nm_per_lsb[j]), -32767.0, 32767.0);
    app.valve_control_word[j] = control_word(joint_mode);
    app.valve_torque_setpoint[j] = static_cast<std::int16_t>(raw);
    manager_.node().pdo().trigger(j);
  }
  return transmit(0);
}

SendStatus ControllerBus::send_hold() noexcept {
  return send_torque_demands({0.0, 0.0, 0.0}, ValveMode::Hold);
}

SendStatus ControllerBus::send_nmt(NmtCommand command, std::uint8_t node) noexcept {
  if (node > 0x7F || co::to_nmt_command(static_cast<std::uint8_t>(command)) == std::nullopt) {
    return SendStatus::Invalid;
  }
  return port_.send(co::make_nmt_command(static_cast<co::NmtCommand>(command), node));
}

void ControllerBus::start_boot() noexcept {
  boot_.start(clock_.now_ns());
}

BootStatus ControllerBus::boot_status() const noexcept {
  BootStatus status;
  status.started = boot_.started();
  status.complete = boot_.complete();
  status.completed_ns = boot_.completed_ns();
  std::int64_t first_start = 0;
  for (const co::NodeBootReport& r : boot_.reports()) {
    if (r.started_ns != 0 && (first_start == 0 || r.started_ns < first_start)) {
      first_start = r.started_ns;
    }
  }
  status.started_ns = first_start;
  if (const co::NodeBootReport* failure = boot_.first_failure(); failure != nullptr) {
    status.failed = true;
    status.failure = *failure;
    for (std::size_t k = 0; k < kRemoteNodeCount; ++k) {
      if (device_node(k) == failure->node) {
        status.device = k;
      }
    }
  }
  return status;
}

SendStatus ControllerBus::service() noexcept {
  const std::int64_t now_ns = clock_.now_ns();
  boot_.step(now_ns);
  const std::size_t budget =
      boot_.complete() ? plan_.sdo_frames_per_cycle : plan_.sdo_frames_per_cycle_boot;
  return transmit(budget);
}

SendStatus ControllerBus::transmit(std::size_t sdo_budget) noexcept {
  const std::int64_t now_ns = clock_.now_ns();
  // PDOs, EMCY, the SDO server's responses and the heartbeat first, then the clients' requests:
  // on the wire they rank below the PDOs anyway (0x600 + node), here they also queue after.
  std::size_t n = manager_.node().poll(now_ns, std::span<CanFrame>(out_).first(out_.size() / 2));
  n += pool_.poll(now_ns, std::span<CanFrame>(out_).subspan(n), sdo_budget);
  SendStatus first_failure = SendStatus::Ok;
  for (std::size_t i = 0; i < n; ++i) {
    const SendStatus status = port_.send(out_[i]);
    if (status != SendStatus::Ok && first_failure == SendStatus::Ok) {
      first_failure = status;
    }
  }
  return first_failure;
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
