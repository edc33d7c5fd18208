# hal/: the only code that calls the operating system: CAN buses (SocketCAN, and the in-process
# virtual bus behind the same CanBus interface), candump log files and the loop's frame log, the
# monotonic clock and absolute sleep, real-time set-up, the log thread, the stop signal, text files
# and the OS entropy source. It carries protocol/'s frames; it depends on nothing else first-party.
add_library(auv_hal STATIC
  src/clock.cpp
  src/virtual_bus.cpp
  src/socketcan_bus.cpp
  src/candump_log.cpp
  src/text_file.cpp
  src/log_thread.cpp
  src/realtime.cpp
  src/random.cpp
  src/stop_signal.cpp)
target_include_directories(auv_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(Threads REQUIRED)
target_link_libraries(auv_hal PUBLIC auv_protocol Threads::Threads)
target_compile_options(auv_hal PRIVATE -fno-exceptions)
auv_warnings(auv_hal)
