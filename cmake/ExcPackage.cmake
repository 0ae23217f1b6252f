# Debian packages (CPack DEB, one per install component of cmake/ExcInstall.cmake), built for the
# target architecture of the configuration: arm64 from the aarch64 preset, armhf from armhf, the
# host's otherwise.
#
#   excavator-fw     the ECU: excavator-fw, the systemd units, /etc/excavator, the docs
#   excavator-tools  the PC side: excavator-plant, -sim, -eds, -replay, -monitor
#   excavator-dev    the SDK: headers, static libraries, the CMake package
#
#   toolchain/dev package [aarch64|armhf]     build the preset (prefix /usr, hardening, man pages), cpack
#   cd build/aarch64 && cpack -G DEB          by hand (after `toolchain/dev cross aarch64`)
#
# ctest deploy.deb_aarch64 (tests/deploy/check_debs.sh) builds them from build/aarch64 and runs
# lintian and the hardening checks on them. The packages never enable or start the controller
# (postinst only reloads systemd).
set(CPACK_PACKAGE_NAME excavator-arm-controller)
set(CPACK_PACKAGE_VENDOR "Excavator arm controller project")
set(CPACK_PACKAGE_CONTACT "Excavator arm controller maintainers <maintainers@excavator.invalid>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL fw tools dev)
set(CPACK_COMPONENTS_GROUPING IGNORE)
# Install into a staging DESTDIR with the final prefix, so that absolute destinations (/etc) stay
# inside the package and never touch the build machine.
set(CPACK_SET_DESTDIR ON)
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  message(STATUS "ExcPackage: CMAKE_INSTALL_PREFIX is ${CMAKE_INSTALL_PREFIX}; a Debian package "
                 "wants /usr (the cross presets and toolchain/dev package set it)")
endif()

set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${EXC_DEB_ARCH})
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # excavator-fw_0.1.0_arm64.deb
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# dpkg-shlibdeps cannot see a cross target's libraries on the build machine, so the run-time
# dependencies are stated from the binaries' symbol versions (aarch64-linux-gnu-objdump -T with
# Debian 12's cross g++ 12: GLIBC_2.34, GLIBCXX_3.4.29 = libstdc++ of GCC 11, GCC_3.0).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)
set(EXC_DEB_LIBS "libc6 (>= 2.34), libstdc++6 (>= 11), libgcc-s1")

# excavator-fw: the ECU. ip(8) for the CAN set-up unit, systemd for the units,
# init-system-helpers for deb-systemd-invoke in prerm (Essential since Debian 12, so lintian
# wants a version: 1.54 as debhelper's dh_installsystemd writes); can-utils for the bring-up
# checks.
set(CPACK_DEBIAN_FW_PACKAGE_NAME excavator-fw)
set(CPACK_DEBIAN_FW_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_FW_PACKAGE_DEPENDS
    "${EXC_DEB_LIBS}, libsodium23 (>= 1.0.18), iproute2, systemd, init-system-helpers (>= 1.54~)")
set(CPACK_DEBIAN_FW_PACKAGE_RECOMMENDS "can-utils")
set(CPACK_DEBIAN_FW_PACKAGE_SUGGESTS "excavator-tools, rt-tests, linux-image-rt-${EXC_DEB_ARCH}")
set(CPACK_COMPONENT_FW_DESCRIPTION
    "robust adaptive excavator arm controller for the ECU (1 kHz on SocketCAN)
The controller of a hydraulic excavator arm (boom, stick, bucket): the robust
adaptive law of N. T.-T. Vu (2019) at 1 kHz on a Linux ECU, talking to three
absolute encoders and three proportional valves over SocketCAN, under a safety
supervisor that keeps the valves at hold outside RUN. Configuration in
/etc/excavator; systemd units excavator-fw.service, excavator-can@.service and
excavator-agent.service (program download over the bus, CiA 302-3, with ed25519
signed images), none enabled nor started by the package.")

# excavator-tools: the PC side of bench tests.
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME excavator-tools)
set(CPACK_DEBIAN_TOOLS_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_TOOLS_PACKAGE_DEPENDS "${EXC_DEB_LIBS}, libsodium23 (>= 1.0.18)")
set(CPACK_DEBIAN_TOOLS_PACKAGE_RECOMMENDS "python3-matplotlib")
set(CPACK_DEBIAN_TOOLS_PACKAGE_SUGGESTS "excavator-fw, can-utils")
set(CPACK_COMPONENT_TOOLS_DESCRIPTION
    "PC tools of the excavator arm controller: plant, simulator, bus tools
The PC side of bench tests of excavator-fw: excavator-plant (the software arm,
three encoders and three valves on a CAN binding), excavator-sim (controller
and arm in lockstep on simulated time), excavator-eds (CANopen EDS/DCF files),
excavator-replay (plays a candump -L log onto a binding), excavator-monitor
(frame rates, bus load and the controller's live telemetry in a terminal),
excavator-canopen (CANopen service of any node: SDO reads and writes, NMT
commands, the node's identity, program download) and excavator-image (keys and
signed firmware images).")

# excavator-dev: the SDK.
set(CPACK_DEBIAN_DEV_PACKAGE_NAME excavator-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "libeigen3-dev (>= 3.4), libtomlplusplus-dev, libcli11-dev")
set(CPACK_DEBIAN_DEV_PACKAGE_RECOMMENDS "cmake (>= 3.25)")
set(CPACK_COMPONENT_DEV_DESCRIPTION
    "SDK of the excavator arm controller: headers, static libraries, CMake
Headers, static libraries and a CMake package (find_package of
excavator-arm-controller) with the exc:: targets of the excavator arm
controller: control laws and estimator, safety supervisor, executive, HAL
(CAN port contract, protocol, SocketCAN, UDP tunnel and in-memory bindings),
CANopen layer and the arm model.")

# Maintainer scripts and conffiles of excavator-fw (dpkg keeps a locally edited
# /etc/excavator/*.toml on upgrade).
set(EXC_DEB_CONTROL_DIR ${PROJECT_BINARY_DIR}/deploy/debian)
file(MAKE_DIRECTORY ${EXC_DEB_CONTROL_DIR})
set(EXC_DEB_CONFFILES "")
foreach(file excavator-fw.toml paper.toml tuned.toml)
  string(APPEND EXC_DEB_CONFFILES "${EXC_INSTALL_FULL_CONFDIR}/${file}\n")
endforeach()
file(WRITE ${EXC_DEB_CONTROL_DIR}/conffiles "${EXC_DEB_CONFFILES}")
foreach(script postinst prerm postrm)
  file(COPY ${PROJECT_SOURCE_DIR}/firmware/deploy/${script} DESTINATION ${EXC_DEB_CONTROL_DIR}
       FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ
                        WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_FW_PACKAGE_CONTROL_EXTRA
    ${EXC_DEB_CONTROL_DIR}/conffiles ${EXC_DEB_CONTROL_DIR}/postinst ${EXC_DEB_CONTROL_DIR}/prerm
    ${EXC_DEB_CONTROL_DIR}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_SOURCE_GENERATOR "")

include(CPack)
