# tests/vcan/: tests that need a real vcan0 (label "vcan"). run-vcan-tests.sh runs them on this
# host when its kernel has CAN, else inside the QEMU guest of guest/run-in-guest.sh (see
# docs/testing.md). The guest kernel is fetched by toolchain/setup-host.sh.
if(NOT AUV_VCAN_TESTS)
  return()
endif()

set(AUV_VCAN_RUNNER ${CMAKE_CURRENT_SOURCE_DIR}/run-vcan-tests.sh)
set(AUV_VCAN_GUEST_DIR ${CMAKE_CURRENT_SOURCE_DIR}/guest)

# auv_add_vcan_test(NAME name COMMAND cmd [args...] [::: cmd [args...]]... [TIMEOUT s])
# One ctest test (label vcan) that runs the commands against vcan0 through run-vcan-tests.sh:
# all commands of one test share one guest boot (about 8 s each boot); separate tests boot
# separately. Generator expressions ($<TARGET_FILE:tgt>) are allowed in COMMAND.
# Example for a later firmware end-to-end test in the same guest run:
#   auv_add_vcan_test(NAME vcan.all COMMAND $<TARGET_FILE:auv_vcan_tests> ::: $<TARGET_FILE:auv_fw_e2e>)
function(auv_add_vcan_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "COMMAND" ${ARGN})
  if(NOT ARG_NAME OR NOT ARG_COMMAND)
    message(FATAL_ERROR "auv_add_vcan_test: NAME and COMMAND are required")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 900)
  endif()
  add_test(NAME ${ARG_NAME} COMMAND ${AUV_VCAN_RUNNER} ${ARG_COMMAND}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # The guest's own limit stays under ctest's, so a hang is reported by run-in-guest, not killed.
  math(EXPR _guest_timeout "${ARG_TIMEOUT} - 30")
  set_tests_properties(${ARG_NAME} PROPERTIES
    LABELS vcan
    TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "AUV_GUEST_TIMEOUT_S=${_guest_timeout}"
    # Several guests at once would oversubscribe the 2-core build machines and slow each other.
    RESOURCE_LOCK auv_vcan_guest)
endfunction()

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
