# vehicle/: the vehicle description shared by the firmware and the simulator's plant. Library
# auv_vehicle_schema: the config field tables of the controller, the trajectory and the vehicle
# parameters (controller_schema.hpp), read by auv-fw's config and by scenario files alike.
add_library(auv_vehicle_schema STATIC src/controller_schema.cpp)
target_include_directories(auv_vehicle_schema PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_vehicle_schema PUBLIC auv_control auv_hal_config)
auv_warnings(auv_vehicle_schema)
