# Unit tests of the control core. The control sources are compiled into the test with
# EIGEN_RUNTIME_NO_MALLOC so that Eigen heap use inside them asserts (no_allocation_test.cpp).
exc_add_gtest(NAME control_unit_tests
  SOURCES
    law_test.cpp
    estimator_test.cpp
    trajectory_test.cpp
    closed_loop_test.cpp
    no_allocation_test.cpp
    ${PROJECT_SOURCE_DIR}/firmware/control/src/robust_adaptive.cpp
    ${PROJECT_SOURCE_DIR}/firmware/control/src/pd.cpp
    ${PROJECT_SOURCE_DIR}/firmware/control/src/estimator.cpp
    ${PROJECT_SOURCE_DIR}/firmware/control/src/trajectory.cpp
    ${PROJECT_SOURCE_DIR}/firmware/control/src/control_laws.cpp
  LIBS exc_fw_types exc::test_support
  LABELS unit)
target_compile_definitions(control_unit_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC)
