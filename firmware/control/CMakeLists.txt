# exc_fw_control: the control laws (robust adaptive, PD), torque saturation, the encoder state
# estimator and the digging-cycle reference trajectory. Pure: no I/O, no clock, no heap after
# construction. Public headers in firmware/include/exc/fw/.
add_library(exc_fw_control
  src/robust_adaptive.cpp
  src/pd.cpp
  src/estimator.cpp
  src/trajectory.cpp
  src/control_laws.cpp)
add_library(exc::fw_control ALIAS exc_fw_control)
target_link_libraries(exc_fw_control PUBLIC exc_fw_types)
exc_target_defaults(exc_fw_control)
target_link_libraries(exc_firmware INTERFACE exc_fw_control)
