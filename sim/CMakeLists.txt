# exc_sim: the arm model, parameter sets, payload and soil load, integrator. Depends on exc_hal.
add_library(exc_sim
  src/placeholder.cpp)
add_library(exc::sim ALIAS exc_sim)
target_include_directories(exc_sim PUBLIC include)
target_link_libraries(exc_sim PUBLIC exc::hal Eigen3::Eigen)
exc_target_defaults(exc_sim)
