# exc_canopen_tool: what excavator-canopen does apart from its command line: the value codec of the
# CiA 301 types the tool reads and writes (canopen_value.hpp, with REAL64/INTEGER64/UNSIGNED64 of
# its own) and the blocking service client on the CANopen layer's SdoClient and NMT codecs, which
# trusts no SDO frame it did not ask for (service_client.hpp).
find_package(CLI11 2.1 REQUIRED)
add_library(exc_canopen_tool STATIC src/canopen_value.cpp src/service_client.cpp)
add_library(exc::canopen_tool ALIAS exc_canopen_tool)
target_include_directories(exc_canopen_tool PUBLIC include)
target_link_libraries(exc_canopen_tool PUBLIC exc::hal_port exc::canopen)
exc_target_defaults(exc_canopen_tool)

# excavator-canopen: SDO read/write, NMT and a node's identity over any binding (docs/hil.md,
# "CANopen service: excavator-canopen").
add_executable(excavator-canopen src/canopen_main.cpp)
exc_target_defaults(excavator-canopen)
target_link_libraries(excavator-canopen PRIVATE exc_canopen_tool exc_monitor exc::hal_bindings
                                                exc::fw_parameters exc::fw_update CLI11::CLI11)
target_compile_definitions(excavator-canopen PRIVATE EXC_PROJECT_VERSION="${PROJECT_VERSION}")
# GCC 12 at -O2 reports a potential null dereference inside std::string where it inlines CLI11
# 2.1's detail::split(): the same false positive as in hal/params (its CMakeLists.txt).
set_source_files_properties(src/canopen_main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
set_target_properties(excavator-canopen PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                   ${PROJECT_BINARY_DIR}/tools)
