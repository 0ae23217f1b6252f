# exc_fw_app: the ECU program's process-level code (real-time set-up, period schedule, latency
# histogram, stop signals, start-up options); excavator-fw: the program around exc::fw::Executive.
add_library(exc_fw_app src/realtime.cpp src/app_options.cpp)
add_library(exc::fw_app ALIAS exc_fw_app)
target_link_libraries(exc_fw_app PUBLIC exc_fw_types exc_fw_control)
exc_target_defaults(exc_fw_app)
target_link_libraries(exc_firmware INTERFACE exc_fw_app)

if(TARGET exc_fw_executive)
  add_executable(excavator-fw src/fw_main.cpp src/allocation_probe.cpp)
  exc_target_defaults(excavator-fw)
  target_link_libraries(excavator-fw PRIVATE exc_fw_app exc_fw_executive exc_fw_supervisor
                                             exc_fw_control exc::hal exc_fw_config)
  set_target_properties(excavator-fw PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                ${PROJECT_BINARY_DIR}/firmware)
endif()
