exc_add_gtest(NAME hal_unit_tests
  SOURCES joints_test.cpp
  LIBS exc::hal
  LABELS unit)
