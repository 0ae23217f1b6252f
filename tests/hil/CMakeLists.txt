# hil tier: excavator-fw and excavator-plant as separate processes over the UDP tunnel on
# 127.0.0.1 (label hil), and over vcan0 inside user-mode Linux (label uml). The driver is
# hil_test.py (one scenario per ctest test). Each has its own UDP ports, so they can be run side
# by side by hand, but ctest runs them RUN_SERIAL: they measure real-time behaviour, and on this
# 2-core machine a concurrent UML boot or build made them miss deadlines (measured); bounds
# and measured numbers: docs/hil.md. Unit tests of the real-time utilities and the option parser
# (label unit) live here too.
exc_add_gtest(NAME fw_app_unit_tests SOURCES realtime_test.cpp app_options_test.cpp
              LIBS exc_fw_app exc::test_support LABELS unit)

if(TARGET excavator-fw AND TARGET excavator-plant)
  set(EXC_HIL_DRIVER ${CMAKE_CURRENT_SOURCE_DIR}/hil_test.py)
  set(EXC_HIL_PROGRAMS --fw $<TARGET_FILE:excavator-fw> --plant $<TARGET_FILE:excavator-plant>)
  set(port 47410)
  foreach(scenario plant-killed fw-killed garbage sigterm heartbeat-stop freeze-encoder lossy
                   run-on-signal cpu-hog)
    add_test(NAME hil.${scenario}
      COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} ${scenario} ${EXC_HIL_PROGRAMS} --port-base ${port})
    set_tests_properties(hil.${scenario} PROPERTIES LABELS hil TIMEOUT 60 RUN_SERIAL TRUE
                         SKIP_RETURN_CODE 77)
    math(EXPR port "${port} + 10")
  endforeach()
  if(TARGET excavator-sim)
    add_test(NAME hil.tracking_case2
      COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} tracking ${EXC_HIL_PROGRAMS}
              --sim $<TARGET_FILE:excavator-sim> --port-base ${port})
    set_tests_properties(hil.tracking_case2 PROPERTIES LABELS hil TIMEOUT 150 RUN_SERIAL TRUE)
  endif()
  add_test(NAME uml.hil_vcan
    COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} uml ${EXC_HIL_PROGRAMS}
            --uml-run ${PROJECT_SOURCE_DIR}/tests/uml/uml-run.sh --uml-rate-hz 10)
  set_tests_properties(uml.hil_vcan PROPERTIES LABELS uml TIMEOUT 150 RUN_SERIAL TRUE)
endif()

# --- cross ---
add_subdirectory(cross)
