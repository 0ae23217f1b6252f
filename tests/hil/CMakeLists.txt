# hil tier: excavator-fw and excavator-plant as separate processes over the UDP tunnel on
# 127.0.0.1 (label hil), and over vcan0 inside user-mode Linux (label uml). The driver is
# hil_test.py (one scenario per ctest test). Each has its own UDP ports, so they can be run side
# by side by hand, but ctest runs them RUN_SERIAL: they measure real-time behaviour, and on this
# 2-core machine a concurrent UML boot or build made them miss deadlines (measured); bounds
# and measured numbers: docs/hil.md. Unit tests of the real-time utilities and the option parser
# (label unit) live here too.
find_package(nlohmann_json 3.10 REQUIRED)
exc_add_gtest(NAME fw_app_unit_tests SOURCES realtime_test.cpp command_line_test.cpp
                                           loop_statistics_test.cpp telemetry_publisher_test.cpp
              LIBS exc_fw_app exc::hal_bindings exc::test_support nlohmann_json::nlohmann_json
              LABELS unit)
target_compile_definitions(fw_app_unit_tests PRIVATE
                           EXC_TEST_PROJECT_VERSION="${PROJECT_VERSION}")
target_include_directories(fw_app_unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/firmware/app/src)

if(TARGET excavator-fw AND TARGET excavator-plant)
  # hil_test.py's judgements on synthetic telemetry (no programs run).
  add_test(NAME hil.checks_unit
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil_checks_test.py)
  set_tests_properties(hil.checks_unit PROPERTIES LABELS unit)
  set(EXC_HIL_DRIVER ${CMAKE_CURRENT_SOURCE_DIR}/hil_test.py)
  set(EXC_HIL_PROGRAMS --fw $<TARGET_FILE:excavator-fw> --plant $<TARGET_FILE:excavator-plant>)
  set(port 47410)
  foreach(scenario plant-killed fw-killed garbage sigterm heartbeat-stop freeze-encoder lossy
                   run-on-signal cpu-hog)
    add_test(NAME hil.${scenario}
      COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} ${scenario} ${EXC_HIL_PROGRAMS} --port-base ${port})
    # TIMEOUT: two attempts (a run left inconclusive by a machine stall is tried once more).
    set_tests_properties(hil.${scenario} PROPERTIES LABELS hil TIMEOUT 120 RUN_SERIAL TRUE
                         SKIP_RETURN_CODE 77)
    math(EXPR port "${port} + 10")
  endforeach()
  # The plant SIGSTOPped for 1 s in RUN: its catch-up replays the queued frames in simulated time
  # (docs/hil.md). Its own port base, clear of the foreach above (47410..) and the cross test.
  add_test(NAME hil.plant-stall
    COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} plant-stall ${EXC_HIL_PROGRAMS} --port-base 47810)
  set_tests_properties(hil.plant-stall PROPERTIES LABELS hil TIMEOUT 60 RUN_SERIAL TRUE
                       SKIP_RETURN_CODE 77)
  # The CiA 302 boot refusing a device (the plant's injections): a named fault, no start. Their
  # own port bases, clear of the ranges above and of the cross test (47510).
  set(boot_port 47830)
  foreach(scenario boot-wrong-identity boot-refused-mapping)
    add_test(NAME hil.${scenario}
      COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} ${scenario} ${EXC_HIL_PROGRAMS}
              --port-base ${boot_port})
    set_tests_properties(hil.${scenario} PROPERTIES LABELS hil TIMEOUT 60 RUN_SERIAL TRUE
                         SKIP_RETURN_CODE 77)
    math(EXPR boot_port "${boot_port} + 10")
  endforeach()
  if(TARGET excavator-sim)
    add_test(NAME hil.tracking_case2
      COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} tracking ${EXC_HIL_PROGRAMS}
              --sim $<TARGET_FILE:excavator-sim> --port-base ${port})
    set_tests_properties(hil.tracking_case2 PROPERTIES LABELS hil TIMEOUT 300 RUN_SERIAL TRUE
                         SKIP_RETURN_CODE 77)
    # The tracking judgement's own check: it must fail for a worse controller (hil_test.py).
    math(EXPR port "${port} + 10")
    add_test(NAME hil.tracking_catches_a_defect
      COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} tracking-defect ${EXC_HIL_PROGRAMS}
              --sim $<TARGET_FILE:excavator-sim> --port-base ${port})
    set_tests_properties(hil.tracking_catches_a_defect PROPERTIES LABELS hil TIMEOUT 300
                         RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
  endif()
  # The bus tools against the programs (tests/hil/bus_tools_test.py): recording and replay, the
  # monitor, the live telemetry socket, the CANopen service tool.
  if(TARGET excavator-replay AND TARGET excavator-monitor)
    foreach(scenario record-replay monitor telemetry-socket)
      string(REPLACE "-" "_" name ${scenario})
      add_test(NAME hil.${name}
        COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/bus_tools_test.py ${scenario}
                ${EXC_HIL_PROGRAMS} --replay $<TARGET_FILE:excavator-replay>
                --monitor $<TARGET_FILE:excavator-monitor> --port-base ${port})
      set_tests_properties(hil.${name} PROPERTIES LABELS hil TIMEOUT 180 RUN_SERIAL TRUE)
      math(EXPR port "${port} + 10")
    endforeach()
    # excavator-canopen alone against the plant, a scripted peer and the firmware alone
    # (bus_tools_test.py canopen-tool; docs/hil.md "CANopen service").
    if(TARGET excavator-canopen)
      add_test(NAME hil.canopen_tool
        COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/bus_tools_test.py canopen-tool
                ${EXC_HIL_PROGRAMS} --replay $<TARGET_FILE:excavator-replay>
                --monitor $<TARGET_FILE:excavator-monitor>
                --canopen $<TARGET_FILE:excavator-canopen> --port-base ${port})
      set_tests_properties(hil.canopen_tool PROPERTIES LABELS hil TIMEOUT 240 RUN_SERIAL TRUE)
      math(EXPR port "${port} + 10")
    endif()
  endif()
  # Parameters by SDO against excavator-fw alone (tests/hil/parameters_test.py).
  set(EXC_PARAMETERS_TOOL "")
  if(TARGET excavator-canopen)
    set(EXC_PARAMETERS_TOOL --canopen $<TARGET_FILE:excavator-canopen>)
  endif()
  add_test(NAME hil.parameters_sdo
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/parameters_test.py
            --fw $<TARGET_FILE:excavator-fw> ${EXC_PARAMETERS_TOOL} --port-base ${port})
  set_tests_properties(hil.parameters_sdo PROPERTIES LABELS hil TIMEOUT 120 RUN_SERIAL TRUE)
  math(EXPR port "${port} + 10")
  # The same over vcan0 in user-mode Linux, with the plant and excavator-canopen: refused in RUN,
  # accepted in READY, persists across a restart.
  if(TARGET excavator-canopen)
    add_test(NAME uml.parameters_sdo
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/parameters_test.py
              --fw $<TARGET_FILE:excavator-fw> --plant $<TARGET_FILE:excavator-plant>
              --canopen $<TARGET_FILE:excavator-canopen>
              --uml-run ${PROJECT_SOURCE_DIR}/tests/uml/uml-run.sh)
    set_tests_properties(uml.parameters_sdo PROPERTIES LABELS uml TIMEOUT 600 RUN_SERIAL TRUE
                         SKIP_RETURN_CODE 77)
  endif()
  # Program download (CiA 302-3): excavator-agent, excavator-image and excavator-canopen flash
  # over the UDP tunnel (refusals, torn transfers, rollback) and over vcan0 in user-mode Linux
  # (a new build started and READY, a failing one rolled back). docs/deploy.md.
  if(TARGET excavator-canopen AND TARGET excavator-agent)
    set(EXC_FLASH_PROGRAMS --agent $<TARGET_FILE:excavator-agent>
        --image-tool $<TARGET_FILE:excavator-image> --canopen $<TARGET_FILE:excavator-canopen>
        --fw $<TARGET_FILE:excavator-fw>)
    add_test(NAME hil.program_download
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/program_download_test.py
              ${EXC_FLASH_PROGRAMS} --port-base ${port})
    set_tests_properties(hil.program_download PROPERTIES LABELS hil TIMEOUT 300 RUN_SERIAL TRUE)
    math(EXPR port "${port} + 10")
    add_test(NAME uml.program_download
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/program_download_test.py
              ${EXC_FLASH_PROGRAMS} --plant $<TARGET_FILE:excavator-plant>
              --uml-run ${PROJECT_SOURCE_DIR}/tests/uml/uml-run.sh)
    set_tests_properties(uml.program_download PROPERTIES LABELS uml TIMEOUT 900 RUN_SERIAL TRUE)
  endif()
  add_test(NAME uml.hil_vcan
    COMMAND /usr/bin/python3 ${EXC_HIL_DRIVER} uml ${EXC_HIL_PROGRAMS}
            --uml-run ${PROJECT_SOURCE_DIR}/tests/uml/uml-run.sh --uml-rate-hz 10)
  set_tests_properties(uml.hil_vcan PROPERTIES LABELS uml TIMEOUT 150 RUN_SERIAL TRUE)
endif()

# --- cross ---
add_subdirectory(cross)
