# hal/: the only code that calls the OS (CAN buses, clocks, real-time set-up) and the wire codec.
# auv_hal depends on nothing first-party; control/, firmware/ and sim_host/ may depend on it.
add_library(auv_hal STATIC
  src/protocol.cpp
  src/link_receiver.cpp
  src/clock.cpp
  src/virtual_bus.cpp
  src/socketcan_bus.cpp
  src/candump_log.cpp
  src/realtime.cpp)
target_include_directories(auv_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(auv_hal PRIVATE -fno-exceptions)
auv_warnings(auv_hal)

# Host tools (CLI11 for argument parsing).
find_package(CLI11 CONFIG REQUIRED)
# GCC 12 reports a false -Wnull-dereference inside libstdc++'s std::string when CLI11 is inlined
# at -O2 (the location is basic_string.h, not our code); off for the CLI tools only.
function(auv_hal_tool name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE auv_hal CLI11::CLI11)
  auv_warnings(${name})
  target_compile_options(${name} PRIVATE -Wno-null-dereference)
endfunction()

auv_hal_tool(auv-protocol-dump tools/auv_protocol_dump.cpp)
auv_hal_tool(auv-can-decode tools/auv_can_decode.cpp)
auv_hal_tool(auv-can-traffic tools/auv_can_traffic.cpp)
