# bench_hal: encode/decode of every protocol message, the LinkReceiver, CRC, and the virtual bus.
add_executable(bench_hal bench_hal.cpp)
target_link_libraries(bench_hal PRIVATE auv_hal benchmark::benchmark)
auv_warnings(bench_hal)
