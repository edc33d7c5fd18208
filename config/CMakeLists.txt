# config/: the schema-driven TOML layer every config file goes through (config_schema.hpp: field
# tables with units and bounds, unknown keys refused, one error per bad key). Used by the firmware's
# config loader, the vehicle description, the simulator's scenario and node files and the sweeps.
# It reads files through hal's read_text_file() (the OS layer) and parses them with toml++ (built
# with exceptions wherever it is used, so this is a library of its own beside -fno-exceptions code).
find_package(tomlplusplus 3 REQUIRED)
add_library(auv_config STATIC src/config_schema.cpp)
target_include_directories(auv_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_config PUBLIC auv_hal tomlplusplus::tomlplusplus)
auv_warnings(auv_config)
