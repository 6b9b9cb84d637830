# Cross-compiling for the robot's onboard computer: aarch64 Linux (Raspberry Pi 4/5, Jetson-class),
# with Debian's g++-aarch64-linux-gnu. Tests run on the host under qemu-user (Debian qemu-user).
#   cmake --preset aarch64 && cmake --build --preset aarch64 && ctest --preset aarch64
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(WMR_CROSS_TRIPLE aarch64-linux-gnu)
set(WMR_CROSS_SYSROOT /usr/${WMR_CROSS_TRIPLE})  # Debian's multiarch cross sysroot (libc6-dev-arm64-cross)

set(CMAKE_C_COMPILER ${WMR_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${WMR_CROSS_TRIPLE}-g++)

# Look for target libraries and packages only in the target sysroot; programs come from the host.
set(CMAKE_FIND_ROOT_PATH ${WMR_CROSS_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# Eigen is header-only and architecture-independent: use the host's package (libeigen3-dev).
set(Eigen3_DIR /usr/share/eigen3/cmake CACHE PATH "Eigen3 (header-only) package of the host")

# GoogleTest for the target: built from the sources Debian ships (/usr/src/googletest, package
# googletest) inside this build. The GTestConfig.cmake there provides GTest::gtest, GTest::gtest_main,
# GTest::gmock, GTest::gmock_main, so find_package(GTest) and wmr_add_gtest() work unchanged.
set(GTest_DIR ${CMAKE_CURRENT_LIST_DIR}/gtest-from-source CACHE PATH "GoogleTest built from source for the target")

# Target programs (tests, gtest discovery, the simulator for the host-vs-target comparison) run under
# qemu-user; -L gives it the target's dynamic loader and shared libraries. LD_LIBRARY_PATH keeps the
# loader on the cross sysroot's libc: with Debian multiarch arm64 packages installed (libinih-dev:arm64),
# the host's /etc/ld.so.cache lists /lib/aarch64-linux-gnu, and a newer libc.so.6 under the sysroot's
# older ld.so made threaded tests hang.
find_program(WMR_QEMU_AARCH64 NAMES qemu-aarch64 qemu-aarch64-static)
if(NOT WMR_QEMU_AARCH64)
  message(FATAL_ERROR "qemu-aarch64 not found: install Debian's qemu-user (scripts/install-deps.sh)")
endif()
set(CMAKE_CROSSCOMPILING_EMULATOR ${WMR_QEMU_AARCH64} -L ${WMR_CROSS_SYSROOT} -E LD_LIBRARY_PATH=${WMR_CROSS_SYSROOT}/lib)
