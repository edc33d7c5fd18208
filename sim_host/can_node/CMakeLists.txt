# sim_host/can_node/: the simulator's CAN side (sensor models, thruster ESCs, heartbeats,
# scripted topside, lock-step Sync master) and its run against auv-fw over SocketCAN. The plant's
# thrusters are the vehicle description's (vehicle/); the one-process run with auv-fw's loop and
# the `auv-sim can` subcommand are sitl/'s.
find_package(tomlplusplus 3 REQUIRED)

add_library(auv_sim_can STATIC
  src/node_config.cpp
  src/sim_can_node.cpp
  src/can_run.cpp)
target_include_directories(auv_sim_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_sim_can
  PUBLIC auv_sim auv_vehicle auv_hal
  PRIVATE auv_config tomlplusplus::tomlplusplus)
target_compile_definitions(auv_sim_can PUBLIC
  AUV_SIM_CAN_DEFAULT_NODE_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/sensors_default.toml")
auv_warnings(auv_sim_can)
