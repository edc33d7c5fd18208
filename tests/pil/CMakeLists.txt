# tests/pil/: processor in the loop (label pil; docs/deploy.md, "Processor in the loop"). In a
# cross build with AUV_BUILD_PIL (on in the aarch64 and armhf presets): the target's auv-fw and
# auv-sim run on vcan0 in an emulated guest of the target's architecture, compared frame for
# frame with the host build's one-process run (AUV_PIL_HOST_SIM), plus a replay and two faults
# on the target's auv-fw (pil_check.sh). Run by `ctest --preset aarch64` (toolchain/cross-check.sh).
if(NOT CMAKE_CROSSCOMPILING OR NOT TARGET auv-fw OR NOT TARGET auv-sim)
  return()
endif()
set(AUV_PIL_HOST_SIM ${PROJECT_SOURCE_DIR}/build/default/sim_host/auv-sim CACHE FILEPATH
    "The host (x86-64) build's auv-sim, whose one-process run is the PIL test's reference")
if(CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(_auv_pil_arch aarch64)
else()
  set(_auv_pil_arch armhf)
endif()
add_test(NAME pil.${_auv_pil_arch}
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pil_check.sh ${_auv_pil_arch} ${AUV_PIL_HOST_SIM}
          $<TARGET_FILE:auv-fw> $<TARGET_FILE:auv-sim>
          ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
          ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(pil.${_auv_pil_arch} PROPERTIES
  LABELS pil TIMEOUT 900 ENVIRONMENT "AUV_GUEST_TIMEOUT_S=870" RESOURCE_LOCK auv_vcan_guest)
