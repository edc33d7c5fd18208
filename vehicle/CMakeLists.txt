# vehicle/: the vehicle described once for every program: the thruster geometry and its
# allocation, the physical model parameters, the reader of both from an auv-fw config's [vehicle]
# and [[thrusters]], and the config field tables of the controller, the trajectory and the vehicle
# parameters (controller_schema.hpp), read by auv-fw's config and by scenario files alike. Linked
# by the firmware and by the simulator; builds for the vehicle computer. Depends on control/
# (VehicleParams, Vec4) and hal/ (text files, the config schema, the setpoint frame's range), never
# on firmware/ or sim_host/.
find_package(tomlplusplus 3 REQUIRED)

add_library(auv_vehicle STATIC
  src/allocation.cpp
  src/controller_schema.cpp
  src/description.cpp)
target_include_directories(auv_vehicle PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_vehicle PUBLIC auv_control auv_protocol auv_config Eigen3::Eigen
                      PRIVATE tomlplusplus::tomlplusplus)
# The file that describes the vehicle when a program is given none: the shipped auv-fw config,
# whose [vehicle] and [[thrusters]] every program reads through this library.
target_compile_definitions(auv_vehicle PUBLIC
  AUV_VEHICLE_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml")
auv_warnings(auv_vehicle)
