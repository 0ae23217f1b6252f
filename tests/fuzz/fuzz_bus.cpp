// libFuzzer target: ControllerBus::poll and PlantBus::poll over a MemoryBus, with a third endpoint
// (an attacker or a faulty node) that puts arbitrary frames on the bus.
//
// The input is a program: a sequence of operations (inject a raw frame, inject a well-formed frame
// of any type, SYNC, demands, NMT, heartbeats, polls on either side, time steps, plant fault
// injection), at most kMaxOperations. After every operation the invariants below must hold:
//   PlantBus:      a valve is Active only when Operational, without command timeout and without
//                  fault; its demand is finite and within the joint's torque limit; it applies no
//                  torque unless Active.
//   ControllerBus: a fresh encoder sample answers the current SYNC and its position is in range;
//                  the SYNC counter stays in 1..240 once started.
//   Both polls:    every frame read is either accepted or counted under exactly one reason.
#include <fuzzer/FuzzedDataProvider.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "exc/hal/codec.hpp"
#include "exc/hal/controller_bus.hpp"
#include "exc/hal/memory_bus.hpp"
#include "exc/hal/plant_bus.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace exc::hal;  // NOLINT(google-build-using-namespace): test harness

constexpr int kMaxOperations = 400;

enum class Op : std::uint8_t {
  InjectRaw,
  InjectValid,
  ControllerSync,
  ControllerPoll,
  PlantPoll,
  ControllerDemands,
  ControllerNmt,
  ControllerHeartbeat,
  Advance,
  PlantFault,
  kMaxValue = PlantFault,  // for FuzzedDataProvider::ConsumeEnum
};

Joint consume_joint(FuzzedDataProvider& in) {
  return static_cast<Joint>(in.ConsumeIntegralInRange<std::uint8_t>(0, kJointCount - 1));
}

double consume_torque(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange<int>(0, 3)) {
    case 0:
      return in.ConsumeFloatingPoint<double>();  // anything, NaN and infinities included
    case 1:
      return in.ConsumeFloatingPointInRange<double>(-6.0e5, 6.0e5);
    case 2:
      return 0.0;
    default:
      return static_cast<double>(in.ConsumeIntegral<std::int16_t>());
  }
}

std::uint8_t consume_node(FuzzedDataProvider& in) {
  static constexpr std::array<std::uint8_t, 8> kNodes{0x00, 0x01, 0x11, 0x12,
                                                      0x13, 0x21, 0x22, 0x23};
  return in.ConsumeBool() ? in.PickValueInArray(kNodes) : in.ConsumeIntegral<std::uint8_t>();
}

/// A frame some encoder accepts (or, when the values are out of range, nothing).
CodecResult<CanFrame> consume_valid_frame(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange<int>(0, 6)) {
    case 0:
      return encode(
          NmtMessage{static_cast<NmtCommand>(in.PickValueInArray({0x01, 0x02, 0x80, 0x81, 0x82})),
                     consume_node(in)});
    case 1:
      return encode(SyncMessage{in.ConsumeIntegral<std::uint8_t>()});
    case 2:
      return encode(EncoderPosition{
          consume_joint(in),
          in.ConsumeIntegralInRange<std::int32_t>(kEncoderCountsMin, kEncoderCountsMax),
          in.ConsumeIntegral<std::uint8_t>(), in.ConsumeIntegral<std::uint8_t>()});
    case 3:
      return encode(ValveDemand{consume_joint(in), consume_torque(in),
                                static_cast<ValveMode>(in.ConsumeIntegralInRange<int>(0, 3)),
                                in.ConsumeIntegral<std::uint8_t>()});
    case 4:
      return encode(ValveStatus{
          consume_joint(in), static_cast<ValveMode>(in.ConsumeIntegralInRange<int>(0, 2)),
          in.ConsumeBool(), in.ConsumeBool(), in.ConsumeIntegral<std::uint8_t>()});
    case 5:
      return encode(Heartbeat{
          consume_node(in), static_cast<NmtState>(in.PickValueInArray({0x00, 0x04, 0x05, 0x7F}))});
    default: {
      Emergency emergency;
      emergency.node = consume_node(in);
      emergency.error_code = in.ConsumeIntegral<std::uint16_t>();
      emergency.error_register = in.ConsumeIntegral<std::uint8_t>();
      return encode(emergency);
    }
  }
}

CanFrame consume_raw_frame(FuzzedDataProvider& in) {
  CanFrame frame;
  frame.id = in.ConsumeBool() ? in.ConsumeIntegral<std::uint32_t>()
                              : in.ConsumeIntegralInRange<std::uint32_t>(0, 0x7FF);
  frame.flags = in.ConsumeBool() ? in.ConsumeIntegral<std::uint8_t>() : std::uint8_t{0};
  frame.dlc = in.ConsumeIntegralInRange<std::uint8_t>(0, 15);
  for (auto& byte : frame.data) {
    byte = in.ConsumeIntegral<std::uint8_t>();
  }
  return frame;
}

struct Rig {
  SimulatedClock clock{1'000'000'000};
  MemoryBus bus;
  MemoryBus::Endpoint& controller_side = bus.add_endpoint(clock, 64);
  MemoryBus::Endpoint& plant_side = bus.add_endpoint(clock, 64);
  MemoryBus::Endpoint& intruder = bus.add_endpoint(clock, 64);
  ControllerBus controller{controller_side, clock};
  PlantBus plant;
  bool synced = false;

  explicit Rig(const PlantBusConfig& config) : plant(plant_side, clock, config) {}

#ifdef EXC_FUZZ_FRESH_DEMAND_AFTER_START
  // Open finding (docs/safety.md, Trust boundary): after Stop and Start a valve re-applies its
  // old demand. Build with -DEXC_FUZZ_FRESH_DEMAND_AFTER_START to have the fuzzer find it, or to
  // check the fix: a valve that entered Operational is Active only after a demand accepted since.
  std::array<NmtState, kJointCount> last_state{};
  std::array<bool, kJointCount> needs_fresh_demand{};
  std::array<std::int64_t, kJointCount> last_demand_ns{};
  void check_fresh_demand() {
    for (std::size_t i = 0; i < kJointCount; ++i) {
      const auto joint = static_cast<Joint>(i);
      const NmtState state = plant.valve_state(joint);
      if (state == NmtState::Operational && last_state[i] != NmtState::Operational) {
        needs_fresh_demand[i] = true;
      }
      last_state[i] = state;
      const ValveCommand& valve = plant.valve(joint);
      if (valve.received && valve.received_ns != last_demand_ns[i]) {
        needs_fresh_demand[i] = false;
        last_demand_ns[i] = valve.received_ns;
      }
      EXC_FUZZ_CHECK(!(valve.mode == ValveMode::Active && needs_fresh_demand[i]));
    }
  }
#else
  void check_fresh_demand() {}
#endif

  void check() const {
    for (std::size_t i = 0; i < kJointCount; ++i) {
      const auto joint = static_cast<Joint>(i);
      const ValveCommand& valve = plant.valve(joint);
      if (valve.mode == ValveMode::Active) {
        EXC_FUZZ_CHECK(plant.valve_state(joint) == NmtState::Operational);
        EXC_FUZZ_CHECK(!valve.command_timeout);
        EXC_FUZZ_CHECK(!valve.fault);
      } else {
        EXC_FUZZ_CHECK(valve.effective_torque_Nm() == 0.0);
      }
      EXC_FUZZ_CHECK(std::isfinite(valve.torque_Nm));
      EXC_FUZZ_CHECK(std::abs(valve.torque_Nm) <= kTorqueLimits_Nm[i]);
      const EncoderSample& sample = controller.encoder(joint);
      if (sample.fresh) {
        EXC_FUZZ_CHECK(sample.sync_counter == controller.sync_counter());
        EXC_FUZZ_CHECK(sample.position_counts >= kEncoderCountsMin &&
                       sample.position_counts <= kEncoderCountsMax);
      }
    }
    if (synced) {
      EXC_FUZZ_CHECK(is_valid_sync_counter(controller.sync_counter()));
    }
  }

  void controller_poll(std::uint32_t max_frames) {
    const std::uint64_t rejects_before = controller.rejects().total();
    const std::uint64_t accepted_before = controller.frames_accepted();
    const PollResult result = controller.poll(clock.now_ns(), max_frames);
    EXC_FUZZ_CHECK(result.frames <= max_frames);
    EXC_FUZZ_CHECK(result.rejected <= result.frames);
    EXC_FUZZ_CHECK(controller.rejects().total() - rejects_before == result.rejected);
    EXC_FUZZ_CHECK(controller.frames_accepted() - accepted_before ==
                   result.frames - result.rejected);
    EXC_FUZZ_CHECK(result.complete == controller.cycle_complete());
  }

  void plant_poll(std::uint32_t max_frames) {
    const std::uint64_t rejects_before = plant.rejects().total();
    const PlantPollResult result = plant.poll(clock.now_ns(), max_frames);
    EXC_FUZZ_CHECK(result.frames <= max_frames);
    EXC_FUZZ_CHECK(result.rejected <= result.frames);
    EXC_FUZZ_CHECK(result.syncs <= result.frames);
    EXC_FUZZ_CHECK(plant.rejects().total() - rejects_before == result.rejected);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  PlantBusConfig config;
  config.start_operational = in.ConsumeBool();
  config.controller_heartbeat_timeout_ns =
      in.ConsumeBool() ? in.ConsumeIntegralInRange<std::int64_t>(1, 200'000'000) : 0;
  config.valve_status_every_syncs = in.ConsumeIntegral<std::uint8_t>();  // 0 is corrected to 1
  Rig rig(config);
  for (int step = 0; step < kMaxOperations && in.remaining_bytes() > 0; ++step) {
    switch (in.ConsumeEnum<Op>()) {
      case Op::InjectRaw:
        (void)rig.intruder.send(consume_raw_frame(in));
        break;
      case Op::InjectValid: {
        const CodecResult<CanFrame> frame = consume_valid_frame(in);
        if (frame.ok()) {
          (void)rig.intruder.send(frame.value);
        }
        break;
      }
      case Op::ControllerSync:
        (void)rig.controller.send_sync();
        rig.synced = true;
        break;
      case Op::ControllerPoll:
        rig.controller_poll(in.ConsumeIntegralInRange<std::uint32_t>(1, 64));
        break;
      case Op::PlantPoll:
        rig.plant_poll(in.ConsumeIntegralInRange<std::uint32_t>(1, 64));
        break;
      case Op::ControllerDemands: {
        const std::array<double, kJointCount> torque{consume_torque(in), consume_torque(in),
                                                     consume_torque(in)};
        (void)rig.controller.send_torque_demands(
            torque, static_cast<ValveMode>(in.ConsumeIntegralInRange<int>(0, 3)));
        break;
      }
      case Op::ControllerNmt:
        (void)rig.controller.send_nmt(static_cast<NmtCommand>(in.ConsumeIntegral<std::uint8_t>()),
                                      consume_node(in));
        break;
      case Op::ControllerHeartbeat:
        (void)rig.controller.send_heartbeat(
            static_cast<NmtState>(in.ConsumeIntegral<std::uint8_t>()));
        break;
      case Op::Advance:
        rig.clock.advance(in.ConsumeIntegralInRange<std::int64_t>(0, 50'000'000));
        break;
      case Op::PlantFault: {
        const Joint joint = consume_joint(in);
        switch (in.ConsumeIntegralInRange<int>(0, 3)) {
          case 0:
            rig.plant.set_positions({consume_torque(in), consume_torque(in), consume_torque(in)});
            break;
          case 1:
            rig.plant.set_encoder_status(joint, in.ConsumeIntegral<std::uint8_t>());
            break;
          case 2:
            rig.plant.set_encoder_silent(joint, in.ConsumeBool());
            break;
          default:
            rig.plant.set_valve_fault(joint, in.ConsumeBool());
            break;
        }
        break;
      }
    }
    rig.check();
    rig.check_fresh_demand();
  }
  return 0;
}
