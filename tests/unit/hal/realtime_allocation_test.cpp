// The real-time calls of the codecs, the MemoryBus and both drivers allocate nothing.
#include <gtest/gtest.h>

#include <cmath>

#include "exc/hal/controller_bus.hpp"
#include "exc/hal/memory_bus.hpp"
#include "exc/hal/plant_bus.hpp"
#include "exc/test/allocation_counter.hpp"

namespace exc::hal {
namespace {

TEST(RealTime, LockstepCyclesAllocateNothing) {
  SimulatedClock clock;
  MemoryBus bus;
  auto& controller_side = bus.add_endpoint(clock);
  auto& plant_side = bus.add_endpoint(clock);
  ControllerBus controller(controller_side, clock);
  PlantBus plant(plant_side, clock);
  std::size_t complete = 0;
  std::uint64_t rejected = 0;
  {
    exc::test::AllocationGuard guard;
    (void)plant.poll(clock.now_ns());
    (void)controller.send_nmt(NmtCommand::Start);
    for (int k = 0; k < 3000; ++k) {  // 3 s: wraps the counter, heartbeats, status PDOs
      const double s = 1e-3 * k;
      plant.set_positions({0.3 * std::sin(s), -1.0, -0.5 + 0.1 * std::cos(s)});
      (void)controller.send_sync();
      (void)plant.poll(clock.now_ns());
      complete += controller.poll(clock.now_ns()).complete ? 1U : 0U;
      (void)controller.send_torque_demands({1.0e5 * std::sin(s), -2.0e4, 1.0e3}, ValveMode::Active);
      if (k % 100 == 0) {
        (void)controller.send_heartbeat(NmtState::Operational);
      }
      (void)plant.poll(clock.now_ns());
      clock.advance(1'000'000);
    }
    rejected = controller.rejects().total() + plant.rejects().total();
    EXPECT_EQ(guard.allocations(), 0U);
  }
  // The first SYNC (sent right after NMT Start, which the plant handles first) is answered too.
  EXPECT_EQ(complete, 3000U);
  // Demands of the cycles in Pre-operational: none, NMT went first.
  EXPECT_EQ(rejected, 0U);
}

}  // namespace
}  // namespace exc::hal
