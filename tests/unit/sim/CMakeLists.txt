find_package(orocos_kdl REQUIRED)

exc_add_gtest(NAME sim_unit_tests
  SOURCES
    model_test.cpp
    paper_errata_test.cpp
    kdl_comparison_test.cpp
    soil_test.cpp
    parameters_test.cpp
    plant_test.cpp
  LIBS exc::sim exc::test_support ${orocos_kdl_LIBRARIES}
  LABELS unit)
target_include_directories(sim_unit_tests SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(sim_unit_tests PRIVATE
  EXC_SIM_PARAMS_DIR="${PROJECT_SOURCE_DIR}/sim/params")
