# uml tier: SocketCAN on real vcan0 inside user-mode Linux (tests/uml/uml-run.sh).
# The test binaries are built everywhere but run only through uml-run.sh, never directly on the
# host (whose kernel has no CAN).
# bindings_device_exchange_uml_test.cpp runs the device-level exchange shared by all bindings
# (tests/unit/hal/device_exchange.hpp).
add_executable(hal_bindings_uml_tests bindings_uml_test.cpp bindings_device_exchange_uml_test.cpp)
exc_target_defaults(hal_bindings_uml_tests)
target_link_libraries(hal_bindings_uml_tests PRIVATE exc::hal exc::test_support GTest::gtest
                                                     GTest::gtest_main)
target_include_directories(hal_bindings_uml_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/hal)

add_test(NAME uml.hal_bindings
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/uml-run.sh -t 60 $<TARGET_FILE:hal_bindings_uml_tests>)
set_tests_properties(uml.hal_bindings PROPERTIES LABELS uml TIMEOUT 120)

# The harness itself: exit status, timeout, -e, -n, missing kernel.
add_test(NAME uml.uml_run_selftest COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/uml_run_selftest.sh)
set_tests_properties(uml.uml_run_selftest PROPERTIES LABELS uml TIMEOUT 180)
