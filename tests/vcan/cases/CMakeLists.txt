# Tests against a real vcan0 (and interfaces they create). Not discovered by ctest one by one:
# tests/vcan/CMakeLists.txt runs the whole binary inside the QEMU guest (or on a host with CAN).
find_package(GTest REQUIRED)
add_executable(auv_vcan_tests test_socketcan_vcan.cpp vcan_support.cpp)
auv_warnings(auv_vcan_tests)
target_link_libraries(auv_vcan_tests PRIVATE auv_hal GTest::gtest GTest::gtest_main)
# The live modes of the tools are exercised against vcan0 too.
target_compile_definitions(auv_vcan_tests PRIVATE
  AUV_CAN_DECODE_EXE="$<TARGET_FILE:auv-can-decode>"
  AUV_CAN_TRAFFIC_EXE="$<TARGET_FILE:auv-can-traffic>")
add_dependencies(auv_vcan_tests auv-can-decode auv-can-traffic)
