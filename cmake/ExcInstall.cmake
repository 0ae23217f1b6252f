# Installation layout (`cmake --install`), GNUInstallDirs relative to CMAKE_INSTALL_PREFIX, in three
# components (the three Debian packages of cmake/ExcPackage.cmake, docs/deploy.md):
#
# fw (excavator-fw: the ECU)
#   bin/excavator-fw                                      the controller
#   bin/excavator-agent                                   program download over the bus
#   libexec/excavator/excavator-fw-current                what the unit runs: the agent's slot
#   etc/excavator/excavator-fw.toml                       the service's configuration (tuned law)
#   etc/excavator/paper.toml, tuned.toml                  the shipped configurations
#   lib/systemd/system/excavator-fw.service               the controller, SCHED_FIFO, pinned
#   lib/systemd/system/excavator-can@.service             CAN interface set-up (1 Mbit/s, restart-ms)
#   lib/systemd/system/excavator-agent.service            the program download agent (as root)
#   share/doc/excavator-arm-controller/                   deploy.md and the other docs, examples
# tools (excavator-tools: the PC side)
#   bin/excavator-plant, excavator-sim, excavator-eds, excavator-replay, excavator-monitor,
#       excavator-canopen, excavator-image
# dev (excavator-dev: the SDK)
#   include/exc/...                                       the public headers of the libraries
#   lib/libexc_*.a                                        the static libraries
#   lib/cmake/excavator-arm-controller/                   the CMake package: exc:: targets
# every component: share/man/man1/PROGRAM.1.gz (help2man, EXC_MAN_PAGES) and
#   share/doc/PACKAGE/copyright, changelog.gz (the Debian package's own files)
#
# With CMAKE_INSTALL_PREFIX=/usr (the Debian packages) the configuration goes to /etc/excavator
# (GNUInstallDirs' FULL_SYSCONFDIR rule) and the units to /lib/systemd/system (Debian 12 keeps
# units out of /usr/lib until the /usr merge is finished; lintian's systemd-service-file-outside-lib).
# The unit's ExecStart is written at install time, so `cmake --install --prefix X` gives
# X/bin/excavator-fw. docs/deploy.md walks through it; the ctests deploy.install_layout and
# deploy.install_prefix check it, sdk.downstream builds a project against the SDK.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(EXC_CAN_INTERFACE can0 CACHE STRING "CAN interface the installed service binds to")
set(EXC_CAN_BITRATE 1000000 CACHE STRING "CAN bit rate set by excavator-can@.service [bit/s]")
set(EXC_CAN_RESTART_MS 100 CACHE STRING "Automatic bus-off restart delay [ms]")
set(EXC_IP /sbin/ip CACHE FILEPATH "ip(8) on the target (iproute2)")
option(EXC_MAN_PAGES "Generate man pages of the programs with help2man (the Debian packages)" OFF)

# Install destinations (relative where possible, so that `cmake --install --prefix` relocates them)
# and the full paths as the configured prefix sees them.
if(CMAKE_INSTALL_FULL_SYSCONFDIR STREQUAL "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_SYSCONFDIR}")
  set(EXC_INSTALL_CONFDIR ${CMAKE_INSTALL_SYSCONFDIR}/excavator)
else()
  set(EXC_INSTALL_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/excavator)  # /etc/excavator for /usr
endif()
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(EXC_INSTALL_UNITDIR /lib/systemd/system)
else()
  set(EXC_INSTALL_UNITDIR lib/systemd/system)
endif()
set(EXC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/excavator-arm-controller)
# The full path of a destination under a prefix: absolute destinations stay as they are.
function(exc_full_path out destination prefix)
  if(IS_ABSOLUTE "${destination}")
    set(${out} "${destination}" PARENT_SCOPE)
  else()
    set(${out} "${prefix}/${destination}" PARENT_SCOPE)
  endif()
endfunction()
exc_full_path(EXC_INSTALL_FULL_BINDIR ${CMAKE_INSTALL_BINDIR} ${CMAKE_INSTALL_PREFIX})
exc_full_path(EXC_INSTALL_FULL_CONFDIR ${EXC_INSTALL_CONFDIR} ${CMAKE_INSTALL_PREFIX})
exc_full_path(EXC_INSTALL_FULL_UNITDIR ${EXC_INSTALL_UNITDIR} ${CMAKE_INSTALL_PREFIX})
exc_full_path(EXC_INSTALL_FULL_DOCDIR ${CMAKE_INSTALL_DOCDIR} ${CMAKE_INSTALL_PREFIX})

set(EXC_DEPLOY_DIR ${PROJECT_SOURCE_DIR}/firmware/deploy)
set(EXC_DEPLOY_GENERATED ${PROJECT_BINARY_DIR}/deploy)

# Programs (only those this configuration builds) and their component.
set(EXC_PROGRAMS_fw excavator-fw excavator-agent)
set(EXC_PROGRAMS_tools excavator-plant excavator-sim excavator-eds excavator-replay
                       excavator-monitor excavator-canopen excavator-image)
set(EXC_INSTALLED_PROGRAMS "")
foreach(component fw tools)
  foreach(program IN LISTS EXC_PROGRAMS_${component})
    if(TARGET ${program})
      install(TARGETS ${program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
              COMPONENT ${component})
      list(APPEND EXC_INSTALLED_PROGRAMS ${program})
      set(EXC_PROGRAM_COMPONENT_${program} ${component})
    endif()
  endforeach()
endforeach()
list(JOIN EXC_INSTALLED_PROGRAMS " " EXC_INSTALLED_PROGRAMS_TEXT)

# Configuration: the service reads excavator-fw.toml (the tuned law, which is stable at 1 kHz on
# this arm; docs/controller.md); paper.toml reproduces the paper's gains as printed.
install(FILES ${PROJECT_SOURCE_DIR}/firmware/config/examples/tuned.toml
        DESTINATION ${EXC_INSTALL_CONFDIR} RENAME excavator-fw.toml COMPONENT fw)
install(FILES ${PROJECT_SOURCE_DIR}/firmware/config/examples/paper.toml
              ${PROJECT_SOURCE_DIR}/firmware/config/examples/tuned.toml
        DESTINATION ${EXC_INSTALL_CONFDIR} COMPONENT fw)

# systemd units, written at install time from the install prefix (the one `--prefix` gives).
install(CODE "
  set(EXC_CAN_INTERFACE \"${EXC_CAN_INTERFACE}\")
  set(EXC_CAN_BITRATE \"${EXC_CAN_BITRATE}\")
  set(EXC_CAN_RESTART_MS \"${EXC_CAN_RESTART_MS}\")
  set(EXC_IP \"${EXC_IP}\")
  foreach(pair BINDIR=${CMAKE_INSTALL_BINDIR} CONFDIR=${EXC_INSTALL_CONFDIR}
               UNITDIR=${EXC_INSTALL_UNITDIR} DOCDIR=${CMAKE_INSTALL_DOCDIR}
               LIBEXECDIR=${CMAKE_INSTALL_LIBEXECDIR})
    string(REPLACE \"=\" \";\" pair \"\${pair}\")
    list(GET pair 0 name)
    list(GET pair 1 destination)
    if(IS_ABSOLUTE \"\${destination}\")
      set(EXC_INSTALL_FULL_\${name} \"\${destination}\")
    else()
      set(EXC_INSTALL_FULL_\${name} \"\${CMAKE_INSTALL_PREFIX}/\${destination}\")
    endif()
  endforeach()
  foreach(unit excavator-fw.service excavator-can@.service excavator-agent.service
               excavator-fw-current)
    configure_file(\"${EXC_DEPLOY_DIR}/\${unit}.in\" \"${EXC_DEPLOY_GENERATED}/units/\${unit}\" @ONLY)
  endforeach()
" COMPONENT fw)
install(FILES ${EXC_DEPLOY_GENERATED}/units/excavator-fw.service
              ${EXC_DEPLOY_GENERATED}/units/excavator-can@.service
              ${EXC_DEPLOY_GENERATED}/units/excavator-agent.service
        DESTINATION ${EXC_INSTALL_UNITDIR} COMPONENT fw)
install(PROGRAMS ${EXC_DEPLOY_GENERATED}/units/excavator-fw-current
        DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/excavator COMPONENT fw)

# Documentation and examples.
set(EXC_INSTALL_DOCS README.md docs/deploy.md docs/protocol.md docs/safety.md docs/controller.md
                     docs/bindings.md docs/conventions.md docs/timing.md docs/hil.md docs/can/excavator.dbc)
foreach(doc IN LISTS EXC_INSTALL_DOCS)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${doc})
    install(FILES ${PROJECT_SOURCE_DIR}/${doc} DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT fw)
  endif()
endforeach()
install(FILES ${PROJECT_SOURCE_DIR}/firmware/config/examples/paper.toml
              ${PROJECT_SOURCE_DIR}/firmware/config/examples/tuned.toml
              ${EXC_DEPLOY_DIR}/80-can0.network
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples COMPONENT fw)

# The Debian packages' own documentation: copyright (DEP-5, the project's MIT licence) and the
# changelog, gzipped with -9n as Debian policy 12.7 asks, in share/doc/PACKAGE/ of each package.
set(EXC_DEB_PACKAGE_fw excavator-fw)
set(EXC_DEB_PACKAGE_tools excavator-tools)
set(EXC_DEB_PACKAGE_dev excavator-dev)
find_program(EXC_GZIP gzip REQUIRED)
set(EXC_CHANGELOG_GZ ${EXC_DEPLOY_GENERATED}/changelog.gz)
add_custom_command(OUTPUT ${EXC_CHANGELOG_GZ}
  COMMAND ${CMAKE_COMMAND} -E copy ${EXC_DEPLOY_DIR}/debian/changelog ${EXC_DEPLOY_GENERATED}/changelog
  COMMAND ${EXC_GZIP} -9nf ${EXC_DEPLOY_GENERATED}/changelog
  DEPENDS ${EXC_DEPLOY_DIR}/debian/changelog VERBATIM)
add_custom_target(exc_deb_changelog ALL DEPENDS ${EXC_CHANGELOG_GZ})
foreach(component fw tools dev)
  install(FILES ${EXC_DEPLOY_DIR}/debian/copyright ${EXC_CHANGELOG_GZ}
          DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/${EXC_DEB_PACKAGE_${component}}
          COMPONENT ${component})
endforeach()

# Man pages from each program's --help (help2man), gzipped -9n. A cross build runs the program
# under its CMAKE_CROSSCOMPILING_EMULATOR through a wrapper script of the program's name (help2man
# names the page after the file it runs).
if(EXC_MAN_PAGES)
  find_program(EXC_HELP2MAN help2man REQUIRED)
  set(EXC_MAN_NAME_excavator-fw "robust adaptive excavator arm controller (1 kHz, CAN)")
  set(EXC_MAN_NAME_excavator-plant "software plant node of the excavator arm on a CAN binding")
  set(EXC_MAN_NAME_excavator-sim "lockstep simulation of the excavator arm controller")
  set(EXC_MAN_NAME_excavator-eds "CiA 306 EDS/DCF files of the excavator arm's CANopen nodes")
  set(EXC_MAN_NAME_excavator-replay "play a candump -L log onto a CAN binding")
  set(EXC_MAN_NAME_excavator-monitor "live view of the excavator arm's CAN bus and telemetry")
  set(EXC_MAN_NAME_excavator-canopen "CANopen service of a node: SDO read and write, NMT, identity")
  set(EXC_MAN_NAME_excavator-agent "program download agent of the ECU (CiA 302-3, signed images)")
  set(EXC_MAN_NAME_excavator-image "ed25519 keys and signed firmware images for excavator-agent")
  set(EXC_MAN_DIR ${PROJECT_BINARY_DIR}/man)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " EXC_EMULATOR_LINE)
  set(EXC_MAN_PAGES_BUILT "")
  foreach(program IN LISTS EXC_INSTALLED_PROGRAMS)
    set(page ${EXC_MAN_DIR}/${program}.1)
    set(wrapper ${EXC_MAN_DIR}/run/${program})
    file(GENERATE OUTPUT ${wrapper}
         CONTENT "#!/bin/sh\nexec ${EXC_EMULATOR_LINE} $<TARGET_FILE:${program}> \"$@\"\n"
         FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                          WORLD_READ WORLD_EXECUTE)
    add_custom_command(OUTPUT ${page}.gz
      COMMAND ${EXC_HELP2MAN} --no-info --no-discard-stderr
              --version-string=${PROJECT_VERSION} --name=${EXC_MAN_NAME_${program}}
              --source=excavator-arm-controller --output=${page} ${wrapper}
      COMMAND ${EXC_GZIP} -9nf ${page}
      DEPENDS ${program} VERBATIM)
    list(APPEND EXC_MAN_PAGES_BUILT ${page}.gz)
    install(FILES ${page}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1
            COMPONENT ${EXC_PROGRAM_COMPONENT_${program}})
  endforeach()
  add_custom_target(exc_man_pages ALL DEPENDS ${EXC_MAN_PAGES_BUILT})
endif()

# With CPack's stripping (CPACK_STRIP_FILES) also drop what debhelper's dh_strip drops: the
# .comment and .note sections of the programs, and the debugging symbols of the static libraries
# (lintian's binary-has-unneeded-section, unstripped-static-library).
if(CMAKE_STRIP)
  foreach(component fw tools)
    install(CODE "
      if(CMAKE_INSTALL_DO_STRIP)
        foreach(program ${EXC_PROGRAMS_${component}})
          set(path \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/\${program}\")
          if(EXISTS \"\${path}\")
            execute_process(COMMAND \"${CMAKE_STRIP}\" --remove-section=.comment
                                    --remove-section=.note \"\${path}\")
          endif()
        endforeach()
      endif()" COMPONENT ${component})
  endforeach()
endif()

# --- The SDK: public headers, static libraries and a CMake package exporting exc:: targets, so
# that a downstream project can
#   find_package(excavator-arm-controller 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE exc::fw_control exc::hal_bindings)
# Each component keeps its headers beside its sources (docs/conventions.md); here their include
# directories become build-tree-only, and the installed package points at include/.
set(EXC_SDK_TARGETS exc_machine exc_hal_port exc_hal_protocol exc_canopen exc_hal_bindings
                    exc_hal_recording exc_params exc_hal
                    exc_fw_control exc_fw_supervisor exc_fw_executive exc_fw_config exc_sim)
foreach(target IN LISTS EXC_SDK_TARGETS)
  get_target_property(directories ${target} INTERFACE_INCLUDE_DIRECTORIES)
  if(directories)
    set(build_only "")
    foreach(directory IN LISTS directories)
      list(APPEND build_only "$<BUILD_INTERFACE:${directory}>")
      install(DIRECTORY ${directory}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)
    endforeach()
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${build_only}")
  endif()
  string(REGEX REPLACE "^exc_" "" export_name ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name})
endforeach()
install(TARGETS ${EXC_SDK_TARGETS} EXPORT excavator-arm-controllerTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(CMAKE_STRIP)
  install(CODE "
    if(CMAKE_INSTALL_DO_STRIP)
      file(GLOB libraries \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/libexc_*.a\")
      foreach(library \${libraries})
        execute_process(COMMAND \"${CMAKE_STRIP}\" --strip-debug --remove-section=.comment
                                --remove-section=.note \"\${library}\")
      endforeach()
    endif()" COMPONENT dev)
endif()
install(EXPORT excavator-arm-controllerTargets NAMESPACE exc::
        DESTINATION ${EXC_INSTALL_CMAKEDIR} COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/excavator-arm-controllerConfig.cmake.in
  ${PROJECT_BINARY_DIR}/sdk/excavator-arm-controllerConfig.cmake
  INSTALL_DESTINATION ${EXC_INSTALL_CMAKEDIR})
# 0.x: a minor version may break the interface, so only the same minor version is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/sdk/excavator-arm-controllerConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/sdk/excavator-arm-controllerConfig.cmake
              ${PROJECT_BINARY_DIR}/sdk/excavator-arm-controllerConfigVersion.cmake
        DESTINATION ${EXC_INSTALL_CMAKEDIR} COMPONENT dev)

# ctest: install into a staging directory and check the layout, the units (systemd-analyze
# verify when available) and that the installed configuration loads; once with the configured
# prefix, once relocated with --prefix; then build and run a downstream project against the SDK.
if(EXC_BUILD_TESTS)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " EXC_EMULATOR_TEXT)
  set(EXC_CHECK_INSTALL bash ${EXC_DEPLOY_DIR}/check-install.sh --build ${PROJECT_BINARY_DIR}
                        "--programs=${EXC_INSTALLED_PROGRAMS_TEXT}" "--emulator=${EXC_EMULATOR_TEXT}"
                        --man-pages ${EXC_MAN_PAGES})
  foreach(variant layout prefix)
    if(variant STREQUAL "layout")
      set(prefix ${CMAKE_INSTALL_PREFIX})
      set(prefix_argument "")
    else()
      set(prefix /opt/excavator-relocated)
      set(prefix_argument --prefix ${prefix})
    endif()
    foreach(name BINDIR INCLUDEDIR LIBDIR MANDIR DATAROOTDIR LIBEXECDIR)
      exc_full_path(full_${name} ${CMAKE_INSTALL_${name}} ${prefix})
    endforeach()
    exc_full_path(full_CONFDIR ${EXC_INSTALL_CONFDIR} ${prefix})
    exc_full_path(full_UNITDIR ${EXC_INSTALL_UNITDIR} ${prefix})
    exc_full_path(full_DOCDIR ${CMAKE_INSTALL_DOCDIR} ${prefix})
    add_test(NAME deploy.install_${variant}
             COMMAND ${EXC_CHECK_INSTALL} ${prefix_argument}
                     --bindir ${full_BINDIR} --confdir ${full_CONFDIR} --unitdir ${full_UNITDIR}
                     --docdir ${full_DOCDIR} --includedir ${full_INCLUDEDIR}
                     --libdir ${full_LIBDIR} --mandir ${full_MANDIR} --libexecdir ${full_LIBEXECDIR}
                     --datarootdir ${full_DATAROOTDIR})
    # RESOURCE_LOCK: `cmake --install` writes install_manifest.txt into the build tree, which the
    # other installing tests share (sdk.downstream); one at a time. Both install tests failed
    # once at the start of a clean-clone asan run, in parallel, and never again alone or together;
    # their output was not kept, so this is the likely race removed, not a proven cause.
    set_tests_properties(deploy.install_${variant} PROPERTIES LABELS unit TIMEOUT 120
                         SKIP_RETURN_CODE 77 RESOURCE_LOCK exc_build_tree_install)
  endforeach()
endif()
