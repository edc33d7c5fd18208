# Firmware benchmarks (print figures; not ctest tests).
add_executable(bench_firmware bench_firmware.cpp)
target_include_directories(bench_firmware PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../firmware)
target_link_libraries(bench_firmware PRIVATE auv_firmware benchmark::benchmark)
auv_warnings(bench_firmware)
