# Debian package of the ECU software (CPack DEB): excavator-fw, excavator-plant, the configuration
# in /etc/excavator, the systemd units and the docs. Built for the target architecture of the
# configuration: arm64 from the aarch64 preset, armhf from armhf, the host's otherwise.
#
#   toolchain/dev package [aarch64|armhf]     configure with CMAKE_INSTALL_PREFIX=/usr, build, cpack
#   cd build/aarch64 && cpack -G DEB          by hand (after `toolchain/dev cross aarch64`)
#
# The package never enables or starts the controller (postinst only reloads systemd).
set(CPACK_PACKAGE_NAME excavator-arm-controller)
set(CPACK_PACKAGE_VENDOR "Excavator arm controller project")
set(CPACK_PACKAGE_CONTACT "Excavator arm controller maintainers <maintainers@excavator.invalid>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Robust adaptive excavator arm controller firmware (1 kHz, CANopen on SocketCAN)")
string(CONCAT CPACK_PACKAGE_DESCRIPTION
  "excavator-fw runs the robust adaptive controller of an excavator arm (boom, stick, bucket) "
  "at 1 kHz on a Linux ECU, talking CANopen to three absolute encoders and three proportional "
  "valves over SocketCAN, under a safety supervisor that keeps the valves at hold outside RUN. "
  "excavator-plant is the software plant node for bench tests over the UDP tunnel. "
  "Configuration in /etc/excavator, systemd units excavator-fw.service and "
  "excavator-can@.service.")
set(CPACK_GENERATOR DEB)
# Install into a staging DESTDIR with the final prefix, so that absolute destinations (/etc) stay
# inside the package and never touch the build machine.
set(CPACK_SET_DESTDIR ON)
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  message(STATUS "ExcPackage: CMAKE_INSTALL_PREFIX is ${CMAKE_INSTALL_PREFIX}; a Debian package "
                 "wants /usr (toolchain/dev package sets it)")
endif()

# Architecture of the target, in Debian's names.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(EXC_DEB_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
  set(EXC_DEB_ARCH armhf)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(EXC_DEB_ARCH amd64)
else()
  set(EXC_DEB_ARCH ${CMAKE_SYSTEM_PROCESSOR})
endif()
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${EXC_DEB_ARCH})
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # excavator-arm-controller_0.1.0_arm64.deb
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# dpkg-shlibdeps cannot see a cross target's libraries on the build machine, so the run-time
# dependencies are stated from the binaries' symbol versions (aarch64-linux-gnu-objdump -T with
# Debian 12's cross g++ 12: GLIBC_2.34, GLIBCXX_3.4.29 = libstdc++ of GCC 11, GCC_3.0), plus ip(8)
# for the CAN set-up unit and systemd for the units; can-utils for the bring-up checks.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libc6 (>= 2.34), libstdc++6 (>= 11), libgcc-s1, iproute2, systemd")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "rt-tests, linux-image-rt-${EXC_DEB_ARCH}")

# Maintainer scripts and conffiles (dpkg keeps a locally edited /etc/excavator/*.toml on upgrade).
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
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${EXC_DEB_CONTROL_DIR}/conffiles ${EXC_DEB_CONTROL_DIR}/postinst ${EXC_DEB_CONTROL_DIR}/prerm
    ${EXC_DEB_CONTROL_DIR}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_SOURCE_GENERATOR "")

include(CPack)
