# exc_fw_config: the runtime configuration file of excavator-fw (TOML, toml++), validated before the
# loop starts. toml++ is compiled header-only into this library with TOML_EXCEPTIONS=0 so that
# parse errors come back as a parse_result and no exception can escape (docs/deploy.md).
find_package(tomlplusplus REQUIRED)
get_target_property(EXC_TOML_INCLUDE_DIRS tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)

add_library(exc_fw_config src/config.cpp)
add_library(exc::fw_config ALIAS exc_fw_config)
target_link_libraries(exc_fw_config PUBLIC exc_fw_types exc_fw_control exc_fw_supervisor
                                           exc_fw_executive)
# Only the headers of toml++ (not Debian's compiled, exception-enabled shared library).
target_include_directories(exc_fw_config SYSTEM PRIVATE ${EXC_TOML_INCLUDE_DIRS})
target_compile_definitions(exc_fw_config PRIVATE TOML_HEADER_ONLY=1 TOML_EXCEPTIONS=0
                                                 TOML_ENABLE_FORMATTERS=0)
exc_target_defaults(exc_fw_config)
target_link_libraries(exc_firmware INTERFACE exc_fw_config)

# Shipped configuration files (installed to etc/excavator by cmake/ExcInstall.cmake).
set(EXC_FW_CONFIG_EXAMPLES
  ${CMAKE_CURRENT_SOURCE_DIR}/examples/paper.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/examples/tuned.toml
  CACHE INTERNAL "excavator-fw example configuration files")
