# exc_fw_update: program download over the bus (CiA 302-3). The signed image format and its
# ed25519 signature (libsodium), the agent's core (slots, 1F50h..1F57h, rollback) and its two
# firmware runners; the programs excavator-agent (on the ECU) and excavator-image (keys, signing).
# docs/deploy.md, "Program download over the bus". Not on the real-time path.
find_path(SODIUM_INCLUDE_DIR sodium.h REQUIRED)
find_library(SODIUM_LIBRARY sodium REQUIRED)
add_library(exc_fw_update src/update_image.cpp src/program_agent.cpp src/firmware_runner.cpp)
add_library(exc::fw_update ALIAS exc_fw_update)
target_include_directories(exc_fw_update PUBLIC include)
target_include_directories(exc_fw_update SYSTEM PRIVATE ${SODIUM_INCLUDE_DIR})
target_link_libraries(exc_fw_update PUBLIC exc::canopen PRIVATE ${SODIUM_LIBRARY})
exc_target_defaults(exc_fw_update)

find_package(CLI11 2.1 REQUIRED)
foreach(program agent image)
  add_executable(excavator-${program} src/${program}_main.cpp)
  exc_target_defaults(excavator-${program})
  target_link_libraries(excavator-${program} PRIVATE exc_fw_update exc::hal_bindings CLI11::CLI11)
  target_compile_definitions(excavator-${program} PRIVATE EXC_PROJECT_VERSION="${PROJECT_VERSION}")
  set_target_properties(excavator-${program} PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                       ${PROJECT_BINARY_DIR}/firmware)
  set_source_files_properties(src/${program}_main.cpp PROPERTIES COMPILE_OPTIONS
                                                                 -Wno-null-dereference)
endforeach()
