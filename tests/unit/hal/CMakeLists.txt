exc_add_gtest(NAME hal_unit_tests
  SOURCES
    joints_test.cpp
    codec_test.cpp
    memory_bus_test.cpp
    device_exchange_test.cpp
    bus_load_test.cpp
    realtime_allocation_test.cpp
  LIBS exc::hal exc::test_support
  LABELS unit)

# DBC cross-check: the C++ codecs against docs/can/excavator.dbc read by an independent parser
# (npm package candied in tests/dbc; toolchain/dev runs `npm ci` there).
set(EXC_DBC_DIR ${PROJECT_SOURCE_DIR}/tests/dbc)
add_executable(dbc_samples ${EXC_DBC_DIR}/dbc_samples.cpp)
exc_target_defaults(dbc_samples)
target_link_libraries(dbc_samples PRIVATE exc::hal)
find_program(EXC_NODE_EXE NAMES node nodejs)
if(EXC_NODE_EXE)
  add_test(NAME hal.dbc_matches_codecs
    COMMAND ${EXC_NODE_EXE} ${EXC_DBC_DIR}/check_dbc.js ${PROJECT_SOURCE_DIR}/docs/can/excavator.dbc
            ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:dbc_samples>
    WORKING_DIRECTORY ${EXC_DBC_DIR})
  set_tests_properties(hal.dbc_matches_codecs PROPERTIES LABELS unit TIMEOUT 60)
else()
  message(WARNING "node not found: the DBC cross-check test hal.dbc_matches_codecs is not registered")
endif()

# --- bindings ---
exc_add_gtest(NAME hal_bindings_tests
  SOURCES bindings_udp_test.cpp bindings_factory_test.cpp bindings_socketcan_test.cpp
          bindings_device_exchange_test.cpp bindings_realtime_test.cpp
  LIBS exc::hal exc::test_support
  LABELS unit)
