# Trust-boundary tests: frames from unexpected node ids are ignored and counted (ControllerBus,
# PlantBus); NMT handling while valves are Active; the pure UDP datagram parser agrees with the
# UDP tunnel port on loopback.
exc_add_gtest(NAME reliability_unit_tests
  SOURCES trust_boundary_test.cpp nmt_safety_test.cpp udp_parse_datagram_test.cpp
  LIBS exc::hal
  LABELS unit)
