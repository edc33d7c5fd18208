# Firmware benchmarks (print figures; not ctest tests).
add_executable(bench_firmware bench_firmware.cpp)
target_include_directories(bench_firmware PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../firmware)
target_link_libraries(bench_firmware PRIVATE auv_firmware benchmark::benchmark)
auv_warnings(bench_firmware)

# CanAdapter in real time on this host (no CAN needed): run_realtime over an in-process link
# fed by a sensor thread, optionally with --log's frame log and LogThread; prints the compute
# time's p50/p99/max (docs/firmware.md, "Real-time compute on this host").
add_executable(bench_realtime bench_realtime.cpp)
target_include_directories(bench_realtime PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../firmware)
target_link_libraries(bench_realtime PRIVATE auv_firmware)
auv_warnings(bench_realtime)
