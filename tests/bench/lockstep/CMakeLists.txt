# bench_lockstep: one whole lockstep cycle and a full 30 s run (Google Benchmark, never run by
# ctest). lockstep_tuning: the tuning-study tool of docs/controller.md ("Lockstep tuning").
add_executable(lockstep_tuning lockstep_tuning.cpp)
exc_target_defaults(lockstep_tuning)
target_link_libraries(lockstep_tuning PRIVATE exc::sim_lockstep)

add_executable(bench_lockstep bench_lockstep.cpp)
exc_target_defaults(bench_lockstep)
target_link_libraries(bench_lockstep PRIVATE exc::sim_lockstep benchmark::benchmark
  benchmark::benchmark_main)
