# exc_sim_lockstep: the closed loop of firmware executive and plant on a MemoryBus with simulated
# time, plus the computed-torque reference law. excavator-sim: the paper-reproduction program.
add_library(exc_sim_lockstep STATIC
  src/computed_torque.cpp
  src/lockstep.cpp
  src/results.cpp)
add_library(exc::sim_lockstep ALIAS exc_sim_lockstep)
target_include_directories(exc_sim_lockstep PUBLIC include)
target_link_libraries(exc_sim_lockstep PUBLIC exc::sim exc_firmware)
exc_target_defaults(exc_sim_lockstep)

add_executable(excavator-sim src/main.cpp)
target_link_libraries(excavator-sim PRIVATE exc_sim_lockstep)
target_compile_definitions(excavator-sim PRIVATE
  EXC_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_results.py")
set_target_properties(excavator-sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/sim)
exc_target_defaults(excavator-sim)
