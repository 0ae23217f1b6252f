# excavator-plant: the software plant node (encoders + valve drivers on a CAN port, ArmPlant in
# real time, fault injection). Depends on exc::sim and exc::hal only. docs/hil.md.
add_executable(excavator-plant src/plant_main.cpp src/fault_port.cpp)
exc_target_defaults(excavator-plant)
target_link_libraries(excavator-plant PRIVATE exc::sim exc::hal)
set_target_properties(excavator-plant PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/sim)
