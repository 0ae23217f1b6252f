// Cost of one dynamics evaluation and of one 1 ms plant step (10 RK4 substeps of 0.1 ms).
#include <benchmark/benchmark.h>

#include "exc/sim/arm_plant.hpp"

namespace {

using exc::sim::ArmModel;
using exc::sim::ArmPlant;
using exc::sim::ArmState;
using exc::sim::SoilParameters;
using exc::sim::Vec3;

const Vec3 kDigPose{0.3, -1.6, -0.9};  // bucket tip about 0.34 m below the ground line
const Vec3 kVelocity{0.1, 0.2, -0.3};

void BM_ForwardDynamics(benchmark::State& state) {
  const ArmModel model(exc::sim::parameter_set("rated-payload").value());
  Vec3 q = kDigPose;
  for (auto _ : state) {
    benchmark::DoNotOptimize(q);
    Vec3 qdd = model.forward_dynamics(q, kVelocity, Vec3{1e5, 2e4, 5e3}, Vec3::Zero());
    benchmark::DoNotOptimize(qdd);
  }
}
BENCHMARK(BM_ForwardDynamics);

void BM_InverseDynamics(benchmark::State& state) {
  const ArmModel model(exc::sim::parameter_set("rated-payload").value());
  Vec3 q = kDigPose;
  for (auto _ : state) {
    benchmark::DoNotOptimize(q);
    Vec3 tau = model.inverse_dynamics(q, kVelocity, Vec3{0.1, -0.2, 0.3});
    benchmark::DoNotOptimize(tau);
  }
}
BENCHMARK(BM_InverseDynamics);

void BM_PlantAcceleration(benchmark::State& state) {
  // Full right-hand side evaluated 4x per RK4 substep: dynamics + soil + end stops.
  const ArmPlant plant(exc::sim::parameter_set("rated-payload").value(), SoilParameters{});
  Vec3 q = kDigPose;
  for (auto _ : state) {
    benchmark::DoNotOptimize(q);
    Vec3 qdd = plant.acceleration(q, kVelocity, Vec3{1e5, 2e4, 5e3});
    benchmark::DoNotOptimize(qdd);
  }
}
BENCHMARK(BM_PlantAcceleration);

void BM_PlantStep1ms(benchmark::State& state) {
  SoilParameters soil;
  soil.enabled = state.range(0) != 0;
  ArmPlant plant(exc::sim::parameter_set("rated-payload").value(), soil);
  const ArmState start{kDigPose, kVelocity};
  plant.set_state(start);
  const Vec3 hold = plant.model().gravity(kDigPose);
  long steps = 0;
  for (auto _ : state) {
    plant.step(hold, 1e-3);  // 10 substeps of 0.1 ms
    if (++steps == 1000) {   // stay near the digging pose
      plant.set_state(start);
      steps = 0;
    }
  }
  state.SetLabel(soil.enabled ? "soil on, 10 RK4 substeps" : "soil off, 10 RK4 substeps");
}
BENCHMARK(BM_PlantStep1ms)->Arg(0)->Arg(1);

}  // namespace
