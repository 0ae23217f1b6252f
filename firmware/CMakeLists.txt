# The ECU program's code. Each component is its own library with its public headers beside its
# sources (<component>/include/exc/fw/), linking only what it uses; exc::firmware is the umbrella
# the programs link. The control laws depend on the machine description only, never on the HAL.
add_library(exc_firmware INTERFACE)
add_library(exc::firmware ALIAS exc_firmware)

# Components, in dependency order. Each subdirectory defines exc_fw_<name> and links it into
# exc_firmware with target_link_libraries(exc_firmware INTERFACE exc_fw_<name>).
foreach(component control actuation supervisor executive config parameters update app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
