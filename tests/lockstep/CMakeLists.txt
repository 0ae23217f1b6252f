# Closed-loop lockstep tests: the firmware executive and the plant on a MemoryBus with simulated
# time (sim/lockstep). Deterministic; about 20 full 25 s runs in all.
exc_add_gtest(NAME lockstep_tests
  SOURCES lockstep_test.cpp
  LIBS exc::sim_lockstep
  LABELS lockstep
  TIMEOUT 300)
