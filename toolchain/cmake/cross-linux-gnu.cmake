# Shared part of the Debian cross toolchain files (aarch64-linux-gnu.cmake,
# arm-linux-gnueabihf.cmake). The including file sets AUV_CROSS_TRIPLE, CMAKE_SYSTEM_PROCESSOR
# and AUV_CROSS_QEMU (the qemu-user binary for the target).
#
# Compilers: Debian's <triple>-gcc/g++ 12 (packages g++-aarch64-linux-gnu, g++-arm-linux-gnueabihf;
# toolchain/setup-host.sh --cross). Target libraries and headers come only from /usr/<triple>
# (libc6-dev-<arch>-cross, libstdc++-12-dev-<arch>-cross); host programs from the host.
# Header-only dependencies are taken from the host's /usr/include through package shims in
# cross-packages/ that expose only their own directory (never all of /usr/include, whose glibc
# headers are the host's). GoogleTest is built for the target from /usr/src/googletest by
# AuvCommon.cmake. Test executables run through qemu-user (CMAKE_CROSSCOMPILING_EMULATOR), so
# ctest and gtest_discover_tests work unchanged on the build machine.
set(CMAKE_SYSTEM_NAME Linux)

set(CMAKE_C_COMPILER ${AUV_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${AUV_CROSS_TRIPLE}-g++)
find_program(_auv_cross_cxx ${CMAKE_CXX_COMPILER})
if(NOT _auv_cross_cxx)
  message(FATAL_ERROR "${CMAKE_CXX_COMPILER} not found: run 'sudo toolchain/setup-host.sh --cross'")
endif()

set(CMAKE_FIND_ROOT_PATH /usr/${AUV_CROSS_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# -L: qemu-user loads the target's dynamic loader and shared libraries from the cross sysroot.
find_program(_auv_cross_qemu ${AUV_CROSS_QEMU})
if(_auv_cross_qemu)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${AUV_CROSS_QEMU};-L;/usr/${AUV_CROSS_TRIPLE})
else()
  message(WARNING "${AUV_CROSS_QEMU} not found (package qemu-user): target binaries build but "
                  "ctest cannot run them here. Run 'sudo toolchain/setup-host.sh --cross'.")
endif()

# Header-only packages, found outside the root path on purpose (see above).
set(Eigen3_DIR /usr/share/eigen3/cmake CACHE PATH "Eigen3 config (header-only, arch-independent)")
set(tomlplusplus_DIR ${CMAKE_CURRENT_LIST_DIR}/cross-packages/tomlplusplus
    CACHE PATH "toml++ header-only shim for cross builds")
set(CLI11_DIR ${CMAKE_CURRENT_LIST_DIR}/cross-packages/CLI11 CACHE PATH "CLI11 shim for cross builds")
set(GTest_DIR ${CMAKE_CURRENT_LIST_DIR}/cross-packages/GTest
    CACHE PATH "GoogleTest shim: targets built from source by AuvCommon.cmake")
