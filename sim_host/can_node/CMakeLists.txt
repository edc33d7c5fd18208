# sim_host/can_node/: the simulator's CAN side (sensor models, thruster ESCs, heartbeats,
# scripted topside, lock-step Sync master) and the one-process run with the firmware.
add_library(auv_sim_can STATIC
  src/node_config.cpp
  src/sim_can_node.cpp
  src/can_run.cpp
  src/can_command.cpp)
target_include_directories(auv_sim_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_sim_can
  PUBLIC auv_sim auv_sim_firmware auv_firmware auv_hal CLI11::CLI11
  PRIVATE auv_hal_config tomlplusplus::tomlplusplus)
target_compile_definitions(auv_sim_can PUBLIC
  AUV_SIM_CAN_DEFAULT_NODE_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/sensors_default.toml")
auv_warnings(auv_sim_can)
set_source_files_properties(src/can_command.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

# auv-sim gets the `can` subcommand: its main() calls add_can_command() under this define.
if(TARGET auv-sim)
  target_link_libraries(auv-sim PRIVATE auv_sim_can)
  target_compile_definitions(auv-sim PRIVATE AUV_SIM_HAVE_CAN_NODE=1)
endif()
