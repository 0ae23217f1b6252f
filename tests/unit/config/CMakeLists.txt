# Unit tests of the firmware configuration file (exc_fw_config): shipped examples, defaults, every
# field's range check, unknown keys, wrong types, missing file, overrides, round trip.
exc_add_gtest(NAME config_unit_tests
  SOURCES config_test.cpp
  LIBS exc_fw_config
  LABELS unit)
target_compile_definitions(config_unit_tests PRIVATE
  EXC_CONFIG_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/firmware/config/examples")
