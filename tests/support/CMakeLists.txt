# exc_test_support: helpers shared by the test suites (see allocation_counter.hpp).
add_library(exc_test_support STATIC allocation_counter.cpp)
add_library(exc::test_support ALIAS exc_test_support)
target_include_directories(exc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
exc_target_defaults(exc_test_support)
