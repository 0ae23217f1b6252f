# exc_firmware: the ECU program's pure core (control laws, estimator, trajectory, supervisor,
# executive). Depends on exc_hal.
add_library(exc_firmware
  src/types.cpp)
add_library(exc::firmware ALIAS exc_firmware)
target_include_directories(exc_firmware PUBLIC include)
target_link_libraries(exc_firmware PUBLIC exc::hal Eigen3::Eigen)
exc_target_defaults(exc_firmware)
