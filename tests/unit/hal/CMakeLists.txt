exc_add_gtest(NAME hal_unit_tests
  SOURCES joints_test.cpp
  LIBS exc::hal
  LABELS unit)

# --- bindings ---
exc_add_gtest(NAME hal_bindings_tests
  SOURCES bindings_udp_test.cpp bindings_factory_test.cpp bindings_socketcan_test.cpp
  LIBS exc::hal
  LABELS unit)
