# Unit tests of the CANopen layer (exc_canopen): object dictionary, SDO client/server on the
# in-memory bus, PDO/NMT/EMCY/SYNC, the device dictionaries, EDS/DCF round trip, allocations, the
# CiA 302 boot (plans and sequencer).
exc_add_gtest(NAME canopen_unit_tests
  SOURCES
    od_test.cpp
    sdo_test.cpp
    sdo_deferred_test.cpp
    sdo_stream_test.cpp
    pdo_test.cpp
    nmt_emcy_sync_test.cpp
    profiles_test.cpp
    allocation_test.cpp
    eds_test.cpp
    bus_load_test.cpp
    boot_test.cpp
  LIBS exc::canopen exc::hal exc::test_support
  LABELS unit)
target_compile_definitions(canopen_unit_tests PRIVATE
  EXC_CANOPEN_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  EXC_CANOPEN_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs/canopen")

# The EDS/DCF files against the tables, read by an independent INI parser (Python's configparser),
# with a self-test that mutated files are caught, and the files checked in under docs/canopen/
# equal to what excavator-eds writes now.
add_test(NAME canopen.eds_matches_tables
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_eds.py
          --tool $<TARGET_FILE:excavator-eds> --committed ${PROJECT_SOURCE_DIR}/docs/canopen
          --self-test -- ${CMAKE_CROSSCOMPILING_EMULATOR})
set_tests_properties(canopen.eds_matches_tables PROPERTIES LABELS unit TIMEOUT 120)
