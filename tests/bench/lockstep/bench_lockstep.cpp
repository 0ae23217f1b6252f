// bench_lockstep: the cost of one whole lockstep cycle (executive + bus + plant RK4 substeps) and
// of a full 30 s simulated run of one case and one controller (boot included). The ratio
// 30 s / (time of BM_Full30sRun) is the real-time factor quoted in docs/results.md.
#include <benchmark/benchmark.h>

#include "exc/sim/lockstep.hpp"

namespace {

exc::sim::LockstepOptions options_for(int controller_index) {
  exc::sim::LockstepOptions options;
  options.case_number = 3;
  options.controller =
      std::string(exc::sim::kLockstepControllers[static_cast<std::size_t>(controller_index)]);
  options.record_every = 0;
  return options;
}

void BM_LockstepCycle(benchmark::State& state) {
  exc::sim::LockstepSimulation simulation(options_for(static_cast<int>(state.range(0))));
  if (!simulation.boot()) {
    state.SkipWithError("did not reach RUN");
    return;
  }
  for (auto _ : state) {
    simulation.step();
  }
  state.SetLabel(
      std::string(exc::sim::kLockstepControllers[static_cast<std::size_t>(state.range(0))]));
}
BENCHMARK(BM_LockstepCycle)->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

void BM_Full30sRun(benchmark::State& state) {
  const exc::sim::LockstepOptions options = options_for(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    exc::sim::LockstepSimulation simulation(options);
    if (!simulation.boot()) {
      state.SkipWithError("did not reach RUN");
      return;
    }
    for (int i = 0; i < 30000; ++i) {
      simulation.step();
    }
    benchmark::DoNotOptimize(simulation.plant().state());
  }
  state.SetLabel(
      std::string(exc::sim::kLockstepControllers[static_cast<std::size_t>(state.range(0))]) +
      ", case 3, 30 s simulated");
}
BENCHMARK(BM_Full30sRun)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
