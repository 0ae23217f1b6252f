# Installation layout (`cmake --install`), GNUInstallDirs relative to CMAKE_INSTALL_PREFIX:
#   bin/excavator-fw, bin/excavator-plant                 the ECU program and the PC plant node
#   etc/excavator/excavator-fw.toml                       the service's configuration (tuned law)
#   etc/excavator/paper.toml, tuned.toml                  the shipped configurations
#   lib/systemd/system/excavator-fw.service               the controller, SCHED_FIFO, pinned
#   lib/systemd/system/excavator-can@.service             CAN interface set-up (1 Mbit/s, restart-ms)
#   share/doc/excavator-arm-controller/                   deploy.md and the other docs, examples
# With CMAKE_INSTALL_PREFIX=/usr (the Debian package) the configuration goes to /etc/excavator
# (GNUInstallDirs' FULL_SYSCONFDIR rule). docs/deploy.md walks through it; the ctest
# deploy.install_layout checks it.
include(GNUInstallDirs)

set(EXC_CAN_INTERFACE can0 CACHE STRING "CAN interface the installed service binds to")
set(EXC_CAN_BITRATE 1000000 CACHE STRING "CAN bit rate set by excavator-can@.service [bit/s]")
set(EXC_CAN_RESTART_MS 100 CACHE STRING "Automatic bus-off restart delay [ms]")
set(EXC_IP /sbin/ip CACHE FILEPATH "ip(8) on the target (iproute2)")

# Full paths (as the target sees them) and install destinations (relative where possible, so that
# `cmake --install --prefix` relocates them).
set(EXC_INSTALL_FULL_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
set(EXC_INSTALL_FULL_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/excavator)
set(EXC_INSTALL_FULL_UNITDIR ${CMAKE_INSTALL_PREFIX}/lib/systemd/system)
set(EXC_INSTALL_FULL_DOCDIR ${CMAKE_INSTALL_FULL_DOCDIR})
if(CMAKE_INSTALL_FULL_SYSCONFDIR STREQUAL "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_SYSCONFDIR}")
  set(EXC_INSTALL_CONFDIR ${CMAKE_INSTALL_SYSCONFDIR}/excavator)
else()
  set(EXC_INSTALL_CONFDIR ${EXC_INSTALL_FULL_CONFDIR})  # /etc/excavator for prefix /usr
endif()
set(EXC_INSTALL_UNITDIR lib/systemd/system)

set(EXC_DEPLOY_DIR ${PROJECT_SOURCE_DIR}/firmware/deploy)
set(EXC_DEPLOY_GENERATED ${PROJECT_BINARY_DIR}/deploy)
configure_file(${EXC_DEPLOY_DIR}/excavator-fw.service.in ${EXC_DEPLOY_GENERATED}/excavator-fw.service
               @ONLY)
configure_file(${EXC_DEPLOY_DIR}/excavator-can@.service.in
               ${EXC_DEPLOY_GENERATED}/excavator-can@.service @ONLY)

# Programs (only those this configuration builds).
set(EXC_INSTALLED_PROGRAMS "")
foreach(program excavator-fw excavator-plant)
  if(TARGET ${program})
    install(TARGETS ${program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
    list(APPEND EXC_INSTALLED_PROGRAMS ${program})
  endif()
endforeach()
list(JOIN EXC_INSTALLED_PROGRAMS " " EXC_INSTALLED_PROGRAMS_TEXT)

# Configuration: the service reads excavator-fw.toml (the tuned law, which is stable at 1 kHz on
# this arm; docs/controller.md); paper.toml reproduces the paper's gains as printed.
install(FILES ${PROJECT_SOURCE_DIR}/firmware/config/examples/tuned.toml
        DESTINATION ${EXC_INSTALL_CONFDIR} RENAME excavator-fw.toml COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/firmware/config/examples/paper.toml
              ${PROJECT_SOURCE_DIR}/firmware/config/examples/tuned.toml
        DESTINATION ${EXC_INSTALL_CONFDIR} COMPONENT runtime)

# systemd units.
install(FILES ${EXC_DEPLOY_GENERATED}/excavator-fw.service ${EXC_DEPLOY_GENERATED}/excavator-can@.service
        DESTINATION ${EXC_INSTALL_UNITDIR} COMPONENT runtime)

# Documentation and examples.
set(EXC_INSTALL_DOCS README.md docs/deploy.md docs/protocol.md docs/safety.md docs/controller.md
                     docs/bindings.md docs/conventions.md docs/timing.md docs/hil.md docs/can/excavator.dbc)
foreach(doc IN LISTS EXC_INSTALL_DOCS)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${doc})
    install(FILES ${PROJECT_SOURCE_DIR}/${doc} DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
  endif()
endforeach()
install(FILES ${PROJECT_SOURCE_DIR}/firmware/config/examples/paper.toml
              ${PROJECT_SOURCE_DIR}/firmware/config/examples/tuned.toml
              ${EXC_DEPLOY_DIR}/80-can0.network
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples COMPONENT runtime)

# ctest: install into a staging directory and check the layout, the units (systemd-analyze
# verify when available) and that the installed configuration loads.
if(EXC_BUILD_TESTS)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " EXC_EMULATOR_TEXT)
  add_test(NAME deploy.install_layout
           COMMAND bash ${EXC_DEPLOY_DIR}/check-install.sh
                   --build ${PROJECT_BINARY_DIR}
                   --bindir ${EXC_INSTALL_FULL_BINDIR}
                   --confdir ${EXC_INSTALL_FULL_CONFDIR}
                   --unitdir ${EXC_INSTALL_FULL_UNITDIR}
                   --docdir ${EXC_INSTALL_FULL_DOCDIR}
                   --programs "${EXC_INSTALLED_PROGRAMS_TEXT}"
                   --emulator "${EXC_EMULATOR_TEXT}")
  set_tests_properties(deploy.install_layout PROPERTIES LABELS unit TIMEOUT 120
                       SKIP_RETURN_CODE 77)
endif()
