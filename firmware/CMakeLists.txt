# firmware/: the vehicle application (auv-fw). auv_firmware holds everything but main() so the
# tests, the benchmarks and the one-process SITL run (sitl/) drive the very same loop code. The
# thrust allocation and the [vehicle]/[[thrusters]] reader come from vehicle/.
find_package(tomlplusplus 3 REQUIRED)

add_library(auv_firmware STATIC
  src/estimation/nav_filter.cpp
  src/estimation/nav_prediction.cpp
  src/estimation/nav_fusion.cpp
  src/estimation/nav_output_predictor.cpp
  src/estimation/fusion_horizon.cpp
  src/estimation/sensor_frontend.cpp
  src/estimation/thruster_model.cpp
  src/core/vehicle_core.cpp
  src/core/mode_manager.cpp
  src/core/command_authority.cpp
  src/core/command_queue.cpp
  src/core/config.cpp
  src/can/can_adapter.cpp
  src/can/time_base.cpp
  src/drivers/lockstep.cpp
  src/drivers/realtime.cpp
  src/report/summary.cpp
  src/report/loop_events.cpp)
target_include_directories(auv_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_firmware PUBLIC auv_vehicle auv_control auv_protocol auv_hal Eigen3::Eigen
                      PRIVATE auv_config tomlplusplus::tomlplusplus)
target_compile_definitions(auv_firmware PUBLIC
  AUV_FW_DEFAULT_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/auv-fw.toml")
auv_warnings(auv_firmware)

find_package(CLI11 2 REQUIRED)
add_executable(auv-fw app/main.cpp)
target_link_libraries(auv-fw PRIVATE auv_firmware CLI11::CLI11)
auv_warnings(auv-fw)
# GCC 12 reports -Wnull-dereference inside libstdc++'s std::string as inlined into CLI11's
# header-only parser (third-party false positive); only the CLI translation unit drops it.
set_source_files_properties(app/main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
