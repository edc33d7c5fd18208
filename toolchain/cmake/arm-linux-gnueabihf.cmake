# CMake toolchain file: 32-bit ARMv7 hard-float Linux (Debian armhf ABI: ARMv7-A, VFPv3-D16,
# Thumb-2), Debian's arm-linux-gnueabihf-g++ 12. Use through the "armhf" preset or
#   cmake -S . -B build/armhf --toolchain toolchain/cmake/arm-linux-gnueabihf.cmake
set(AUV_CROSS_TRIPLE arm-linux-gnueabihf)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(AUV_CROSS_QEMU qemu-arm)
include(${CMAKE_CURRENT_LIST_DIR}/cross-linux-gnu.cmake)
