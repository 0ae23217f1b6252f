add_executable(bench_hal bench_hal.cpp)
exc_target_defaults(bench_hal)
target_link_libraries(bench_hal PRIVATE exc::hal benchmark::benchmark benchmark::benchmark_main)
