# Orocos KDL is a host library: a cross build runs the model tests without the KDL cross-check.
if(CMAKE_CROSSCOMPILING)
  find_package(orocos_kdl QUIET)
else()
  find_package(orocos_kdl REQUIRED)
endif()
set(EXC_SIM_KDL_TEST "")
if(orocos_kdl_FOUND)
  set(EXC_SIM_KDL_TEST kdl_comparison_test.cpp)
endif()

exc_add_gtest(NAME sim_unit_tests
  SOURCES
    model_test.cpp
    paper_errata_test.cpp
    ${EXC_SIM_KDL_TEST}
    soil_test.cpp
    parameters_test.cpp
    plant_test.cpp
    fast_path_test.cpp
  LIBS exc::sim exc::test_support ${orocos_kdl_LIBRARIES}
  LABELS unit)
target_include_directories(sim_unit_tests SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(sim_unit_tests PRIVATE
  EXC_SIM_PARAMS_DIR="${PROJECT_SOURCE_DIR}/sim/params")
