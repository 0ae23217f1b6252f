# Test tiers (ctest labels): unit, lockstep, hil, uml, lint. Benchmarks live in bench/ and are
# built but never run by ctest.
foreach(dir unit/hal unit/firmware unit/sim lockstep hil uml)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(EXC_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
