# bench_control: one step of each control law, one estimator step, one trajectory sample.
add_executable(bench_control bench_control.cpp)
exc_target_defaults(bench_control)
target_link_libraries(bench_control PRIVATE exc_fw_control benchmark::benchmark benchmark::benchmark_main)
