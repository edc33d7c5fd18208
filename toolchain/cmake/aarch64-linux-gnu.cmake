# CMake toolchain file: 64-bit ARM Linux (vehicle computers such as Raspberry Pi 4/5, Jetson,
# i.MX8), Debian's aarch64-linux-gnu-g++ 12. Use through the "aarch64" preset or
#   cmake -S . -B build/aarch64 --toolchain toolchain/cmake/aarch64-linux-gnu.cmake
set(AUV_CROSS_TRIPLE aarch64-linux-gnu)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(AUV_CROSS_QEMU qemu-aarch64)
include(${CMAKE_CURRENT_LIST_DIR}/cross-linux-gnu.cmake)
