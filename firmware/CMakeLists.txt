# The ECU program's code. Each component is its own library (control, supervisor, executive, ...)
# with its public headers in include/exc/fw/; exc::firmware is the umbrella the programs link.
# Depends on exc::hal.
add_library(exc_fw_types INTERFACE)
target_include_directories(exc_fw_types INTERFACE include)
target_link_libraries(exc_fw_types INTERFACE exc::hal Eigen3::Eigen)

add_library(exc_firmware INTERFACE)
add_library(exc::firmware ALIAS exc_firmware)
target_link_libraries(exc_firmware INTERFACE exc_fw_types)

# Components, in dependency order. Each subdirectory defines exc_fw_<name> and links it into
# exc_firmware with target_link_libraries(exc_firmware INTERFACE exc_fw_<name>).
foreach(component control supervisor config executive app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
