# bench_lockstep: one whole lockstep cycle and a full 30 s run (Google Benchmark, never run by
# ctest). lockstep_tuning: the tuning-study tool of docs/controller.md ("Lockstep tuning").
add_executable(lockstep_tuning lockstep_tuning.cpp)
exc_target_defaults(lockstep_tuning)
target_link_libraries(lockstep_tuning PRIVATE exc::sim_lockstep)
