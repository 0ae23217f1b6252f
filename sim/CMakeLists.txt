# The plant side. Components: model (exc::sim: arm model, parameters, payload, soil, integrator),
# plant (the excavator-plant node), lockstep (excavator-sim runner, links the firmware too).
# Depends on exc::hal.
foreach(component model plant lockstep)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
