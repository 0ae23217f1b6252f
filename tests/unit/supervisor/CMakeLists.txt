exc_add_gtest(NAME supervisor_unit_tests
  SOURCES supervisor_test.cpp
  LIBS exc_fw_supervisor exc::test_support
  LABELS unit)
