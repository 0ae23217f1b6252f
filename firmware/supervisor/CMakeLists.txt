# exc_fw_supervisor: the safety state machine (pure: no I/O, no clock, no heap). See docs/safety.md.
add_library(exc_fw_supervisor src/supervisor.cpp)
target_link_libraries(exc_fw_supervisor PUBLIC exc_fw_types exc::hal)
exc_target_defaults(exc_fw_supervisor)
target_link_libraries(exc_firmware INTERFACE exc_fw_supervisor)
