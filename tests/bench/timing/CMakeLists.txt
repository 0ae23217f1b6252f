# Timing benchmark tools (Python, run by toolchain/bench; docs/timing.md). Nothing to build; the
# percentile definitions they share are checked by a unit test.
add_test(NAME timing.stats_selftest
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/timing_stats.py --self-test)
set_tests_properties(timing.stats_selftest PROPERTIES LABELS unit TIMEOUT 30)
