# Cross toolchain: 64-bit ARM Linux ECU (aarch64-linux-gnu), Debian's cross compiler.
#
#   toolchain/dev cross aarch64          configure, build, run the unit tier under qemu-user
#   cmake --preset aarch64 && cmake --build --preset aarch64 && ctest --preset aarch64
#
# Cross-built test programs run on the build host through CMAKE_CROSSCOMPILING_EMULATOR
# (qemu-aarch64 with the target's sysroot), so ctest and gtest_discover_tests work unchanged.
# Dependencies: Eigen and toml++ are used header-only from the host (Eigen3_DIR, tomlplusplus_DIR
# below); GoogleTest has no target build in Debian, so the preset sets EXC_GTEST_FROM_SOURCE and the
# top-level CMakeLists builds /usr/src/googletest (package googletest) for the target. Compiled
# host-only libraries (Orocos KDL) are not available to cross builds.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(EXC_CROSS_TRIPLET aarch64-linux-gnu)
set(EXC_CROSS_SYSROOT /usr/aarch64-linux-gnu)
set(EXC_CROSS_QEMU_NAME qemu-aarch64)

include(${CMAKE_CURRENT_LIST_DIR}/linux-cross-common.cmake)
