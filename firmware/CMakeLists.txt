# firmware/: the vehicle application (auv-fw). auv_firmware holds everything but main() so the
# tests, the benchmarks and the simulator's one-process run drive the very same loop code.
find_package(tomlplusplus 3 REQUIRED)

add_library(auv_firmware STATIC
  src/allocation.cpp
  src/sensor_frontend.cpp
  src/mode_manager.cpp
  src/config.cpp)
target_include_directories(auv_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_firmware PUBLIC auv_control Eigen3::Eigen PRIVATE tomlplusplus::tomlplusplus)
target_compile_definitions(auv_firmware PUBLIC
  AUV_FW_DEFAULT_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/auv-fw.toml")
auv_warnings(auv_firmware)
