# sitl/: software in the loop, the one place that links the firmware and the simulator together:
# the one-process run (the simulator's CAN node and CanAdapter on one virtual bus, lock-step),
# the `auv-sim can` subcommand and the auv-sim executable itself. Host only (AUV_BUILD_SIM).
# auv-sim keeps its path, <build>/sim_host/auv-sim, so scripts and docs need not know where it
# is assembled.
find_package(CLI11 2 REQUIRED)

add_executable(auv-sim app/main.cpp)
target_link_libraries(auv-sim PRIVATE auv_sim_cli CLI11::CLI11)
set_target_properties(auv-sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/sim_host)
auv_warnings(auv-sim)

# The CAN side (sim_host/can_node, AUV_SIM_CAN_NODE) and the firmware: `auv-sim can`.
if(TARGET auv_sim_can)
  add_library(auv_sitl STATIC
    src/one_process_run.cpp
    src/can_case.cpp
    src/can_command.cpp)
  target_include_directories(auv_sitl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(auv_sitl PUBLIC auv_sim_can auv_sim auv_firmware auv_hal CLI11::CLI11
                        PRIVATE auv_config)
  auv_warnings(auv_sitl)
  target_link_libraries(auv-sim PRIVATE auv_sitl)
  target_compile_definitions(auv-sim PRIVATE AUV_SIM_HAVE_CAN_NODE=1)
  set_source_files_properties(src/can_command.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
endif()
# GCC 12 reports -Wnull-dereference inside libstdc++'s std::string as inlined into CLI11's
# header-only parser (a false positive in third-party code); only the CLI translation units
# that include CLI11 drop that one warning.
set_source_files_properties(app/main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
