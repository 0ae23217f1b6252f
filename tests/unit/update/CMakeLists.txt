# Unit tests of program download (exc_fw_update): the signed image format and its verification
# (good, corrupted, wrong key, wrong target, truncated, streamed in every split), and the agent's
# CiA 302-3 objects on the in-memory bus with a fake controller and a fake firmware runner
# (flash, refusals, torn transfers, rollback, refusal in RUN).
exc_add_gtest(NAME update_unit_tests
  SOURCES update_image_test.cpp program_agent_test.cpp flash_time_test.cpp
  LIBS exc_fw_update exc::hal_bindings exc::test_support
  LABELS unit)

# The runners with real processes (a stand-in systemctl, a script as the firmware). Not in the
# cross build: under qemu-user the sysroot's /bin/sh would be the one spawned.
if(NOT CMAKE_CROSSCOMPILING)
  exc_add_gtest(NAME firmware_runner_tests
    SOURCES firmware_runner_test.cpp
    LIBS exc_fw_update
    LABELS unit)
endif()
