# tests/vcan/: tests that need a real vcan0 (label "vcan"). run-vcan-tests.sh runs them on this
# host when its kernel has CAN, else inside the QEMU guest of guest/run-in-guest.sh (see
# docs/testing.md). The guest kernel is fetched by toolchain/setup-host.sh.
if(NOT AUV_VCAN_TESTS)
  return()
endif()

set(AUV_VCAN_GUEST_DIR ${CMAKE_CURRENT_SOURCE_DIR}/guest)

# auv_add_vcan_test() (toolchain/cmake/AuvCommon.cmake) registers a vcan test from any directory:
# its own guest boot, or several commands in one boot separated by ':::', e.g.
#   auv_add_vcan_test(NAME vcan.all COMMAND $<TARGET_FILE:auv_vcan_tests> ::: $<TARGET_FILE:e2e>)

# Harness self-test: can-utils only, always inside the guest; passes before any project test
# binary exists.
add_test(NAME vcan.harness_selftest COMMAND ${AUV_VCAN_GUEST_DIR}/selftest-host.sh
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(vcan.harness_selftest PROPERTIES
  LABELS vcan TIMEOUT 300 ENVIRONMENT "AUV_GUEST_TIMEOUT_S=240" RESOURCE_LOCK auv_vcan_guest)

# The project's vcan tests (helper-owned tests/vcan/cases/, target auv_vcan_tests).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cases/CMakeLists.txt)
  add_subdirectory(cases)
endif()
if(TARGET auv_vcan_tests)
  auv_add_vcan_test(NAME vcan.auv_vcan_tests COMMAND $<TARGET_FILE:auv_vcan_tests>)
endif()
