# Cross toolchain: 32-bit ARM Linux ECU, hard float (arm-linux-gnueabihf), Debian's cross compiler.
#
#   toolchain/dev cross armhf          configure, build, run the unit tier under qemu-user
#   cmake --preset armhf && cmake --build --preset armhf && ctest --preset armhf
#
# Cross-built test programs run on the build host through CMAKE_CROSSCOMPILING_EMULATOR
# (qemu-arm with the target's sysroot), so ctest and gtest_discover_tests work unchanged.
# Dependencies: Eigen and toml++ are used header-only from the host (Eigen3_DIR, tomlplusplus_DIR
# below); GoogleTest has no target build in Debian, so the preset sets EXC_GTEST_FROM_SOURCE and the
# top-level CMakeLists builds /usr/src/googletest (package googletest) for the target. Compiled
# host-only libraries (Orocos KDL) are not available to cross builds.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(EXC_CROSS_TRIPLET arm-linux-gnueabihf)
set(EXC_CROSS_SYSROOT /usr/arm-linux-gnueabihf)
set(EXC_CROSS_QEMU_NAME qemu-arm)

include(${CMAKE_CURRENT_LIST_DIR}/linux-cross-common.cmake)
