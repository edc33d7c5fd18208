# tests/fuzz/: libFuzzer harnesses (AUV_FUZZ=ON, clang only; preset `fuzz`; docs/testing.md,
# "Fuzzing"). The preset instruments the whole build with -fsanitize=fuzzer-no-link plus ASan and
# UBSan; each harness links libFuzzer's main (-fsanitize=fuzzer). Every harness also gets a ctest
# test (label fuzz) that runs it once over its seed corpus and its regressions, so a fixed finding
# stays fixed: ctest --preset fuzz.
set(AUV_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})

function(auv_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${AUV_FUZZ_DIR})
  auv_warnings(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set(_dirs ${AUV_FUZZ_DIR}/corpus/${name})
  if(EXISTS ${AUV_FUZZ_DIR}/regressions/${name})
    list(APPEND _dirs ${AUV_FUZZ_DIR}/regressions/${name})
  endif()
  # -runs=0 with corpus directories: run every file once, no mutation.
  add_test(NAME fuzz.${name}.corpus COMMAND ${name} -runs=0 ${_dirs})
  set_tests_properties(fuzz.${name}.corpus PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()

# The numeric code (the navigation filter, the thruster model, the control laws, the allocation)
# keeps its edge coverage but not libFuzzer's comparison tracing: traced floating-point loops took
# about 45 % of a receive-path execution, and no branch there compares input bytes the fuzzer
# could solve for (the codec, the time rules and the command authority keep it).
set(_auv_fw_src ${PROJECT_SOURCE_DIR}/firmware/src)
set_source_files_properties(${_auv_fw_src}/nav_filter.cpp ${_auv_fw_src}/fusion_horizon.cpp
  ${_auv_fw_src}/thruster_model.cpp DIRECTORY ${PROJECT_SOURCE_DIR}/firmware
  PROPERTIES COMPILE_OPTIONS -fno-sanitize-coverage=trace-cmp)
file(GLOB _auv_control_sources ${PROJECT_SOURCE_DIR}/control/src/*.cpp)
set_source_files_properties(${_auv_control_sources}
  DIRECTORY ${PROJECT_SOURCE_DIR}/control
  PROPERTIES COMPILE_OPTIONS -fno-sanitize-coverage=trace-cmp)
set_source_files_properties(${PROJECT_SOURCE_DIR}/vehicle/src/allocation.cpp DIRECTORY ${PROJECT_SOURCE_DIR}/vehicle
  PROPERTIES COMPILE_OPTIONS -fno-sanitize-coverage=trace-cmp)

auv_add_fuzzer(fuzz_firmware_rx SOURCES fuzz_firmware_rx.cpp LIBS auv_firmware)
auv_add_fuzzer(fuzz_rx_invariants SOURCES fuzz_rx_invariants.cpp LIBS auv_firmware)
auv_add_fuzzer(fuzz_codec SOURCES fuzz_codec.cpp LIBS auv_hal)
auv_add_fuzzer(fuzz_candump SOURCES fuzz_candump.cpp LIBS auv_hal)
auv_add_fuzzer(fuzz_fw_config SOURCES fuzz_fw_config.cpp LIBS auv_firmware)
if(TARGET auv_sim)
  auv_add_fuzzer(fuzz_scenario SOURCES fuzz_scenario.cpp LIBS auv_sim)
endif()
add_custom_target(fuzzers DEPENDS fuzz_firmware_rx fuzz_rx_invariants fuzz_codec fuzz_candump fuzz_fw_config
                  $<$<TARGET_EXISTS:auv_sim>:fuzz_scenario>)
