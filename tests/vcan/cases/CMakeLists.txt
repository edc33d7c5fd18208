# Tests against a real vcan0 (and interfaces they create). Not discovered by ctest one by one:
# tests/vcan/CMakeLists.txt runs the whole binary inside the QEMU guest (or on a host with CAN).
find_package(GTest REQUIRED)
add_executable(auv_vcan_tests socketcan_vcan_test.cpp vcan_support.cpp)
auv_warnings(auv_vcan_tests)
target_link_libraries(auv_vcan_tests PRIVATE auv_hal GTest::gtest GTest::gtest_main)
# The live modes of the tools are exercised against vcan0 too.
target_compile_definitions(auv_vcan_tests PRIVATE
  AUV_CAN_DECODE_EXE="$<TARGET_FILE:auv-can-decode>"
  AUV_CAN_TRAFFIC_EXE="$<TARGET_FILE:auv-can-traffic>")
add_dependencies(auv_vcan_tests auv-can-decode auv-can-traffic)

# The attacks of docs/protocol.md, "Threat model and limits", that need a real bus, as guest cases (label vcan; docs/testing.md):
# the command-starvation burst (40 valid holds, the operator's disarm the 21st, plain and
# authenticated) and a random flood on the firmware's receive IDs during armed tracking with the
# bench's link check (the MAC on), compared step by step with a clean run.
if(TARGET auv-sim AND TARGET auv-fw)
  auv_add_vcan_test(NAME vcan.command_flood
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_command_flood.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim>
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
            ${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml
    TIMEOUT 600)
  # The random flood on the IDs hardened against stray frames (docs/testing.md,
  # "vcan.random_flood"); the script run with FLOOD_IDS=all floods all 18 receive IDs.
  auv_add_vcan_test(NAME vcan.random_flood
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_random_flood.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim>
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
            ${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml
    TIMEOUT 900)
endif()
