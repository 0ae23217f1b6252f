# Cross toolchain: 64-bit ARM Linux ECU (aarch64-linux-gnu), Debian's cross compiler.
#
#   toolchain/dev cross aarch64          configure, build, run the unit tier under qemu-user
#   cmake --preset aarch64 && cmake --build --preset aarch64 && ctest --preset aarch64
#
# Cross-built test programs run on the build host through CMAKE_CROSSCOMPILING_EMULATOR
# (qemu-aarch64 with the target's sysroot), so ctest and gtest_discover_tests work unchanged.
# Dependencies: Eigen is header-only and taken from the host (Eigen3_DIR below); GoogleTest has no
# target build in Debian, so the preset sets EXC_GTEST_FROM_SOURCE and the top-level CMakeLists
# builds /usr/src/googletest (package googletest) for the target.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(EXC_CROSS_TRIPLET aarch64-linux-gnu)
set(EXC_CROSS_SYSROOT /usr/aarch64-linux-gnu)

# Fail loudly, naming the package, when a tool is missing.
find_program(EXC_CROSS_CXX NAMES ${EXC_CROSS_TRIPLET}-g++ ${EXC_CROSS_TRIPLET}-g++-12)
find_program(EXC_CROSS_CC NAMES ${EXC_CROSS_TRIPLET}-gcc ${EXC_CROSS_TRIPLET}-gcc-12)
if(NOT EXC_CROSS_CXX OR NOT EXC_CROSS_CC)
  message(FATAL_ERROR
    "aarch64-linux-gnu.cmake: cross compiler ${EXC_CROSS_TRIPLET}-g++ / -gcc not found on PATH. "
    "Install the Debian package g++-aarch64-linux-gnu (toolchain/dev deps cross).")
endif()
find_program(EXC_CROSS_QEMU NAMES qemu-aarch64)
if(NOT EXC_CROSS_QEMU)
  message(FATAL_ERROR
    "aarch64-linux-gnu.cmake: qemu-aarch64 not found on PATH; it runs the cross-built tests. "
    "Install the Debian package qemu-user (toolchain/dev deps cross).")
endif()
if(NOT IS_DIRECTORY ${EXC_CROSS_SYSROOT}/lib)
  message(FATAL_ERROR
    "aarch64-linux-gnu.cmake: target runtime ${EXC_CROSS_SYSROOT}/lib missing (qemu needs it). "
    "Install the Debian package g++-aarch64-linux-gnu (it pulls libc6-dev-*-cross).")
endif()

set(CMAKE_C_COMPILER ${EXC_CROSS_CC})
set(CMAKE_CXX_COMPILER ${EXC_CROSS_CXX})
set(CMAKE_CROSSCOMPILING_EMULATOR ${EXC_CROSS_QEMU} -L ${EXC_CROSS_SYSROOT})

# Libraries and headers only from the target's tree; programs from the host.
set(CMAKE_FIND_ROOT_PATH ${EXC_CROSS_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# Eigen is header-only and architecture independent: use the host's CMake package directly.
if(NOT DEFINED Eigen3_DIR AND EXISTS /usr/share/eigen3/cmake/Eigen3Config.cmake)
  set(Eigen3_DIR /usr/share/eigen3/cmake CACHE PATH "Eigen3 CMake package (host, header-only)")
endif()
