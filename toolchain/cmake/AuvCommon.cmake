# Project-wide compile settings and the one test helper every library uses.
include_guard(GLOBAL)

# No contraction of a*b+c into a fused multiply-add anywhere (docs/deploy.md, "Processor in the
# loop"): GCC contracts by default (-ffp-contract=fast) wherever the target has FMA, which aarch64
# has (and an armhf build for VFPv4) and the x86-64 and Debian armhf (VFPv3-D16) baselines have
# not, so the vehicle computer's build would round differently from the host's. Off, every target computes the same IEEE operations and the
# processor-in-the-loop test can ask for the host's setpoints byte for byte.
add_compile_options(-ffp-contract=off)

# auv_warnings(TARGET): the project's warning set, as errors, on first-party code only.
# Third-party headers (Eigen, GoogleTest) come in through imported targets and are SYSTEM includes.
function(auv_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Werror
    -Wconversion -Wsign-conversion -Wdouble-promotion -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wnull-dereference
    -Wimplicit-fallthrough -Wformat=2)
endfunction()

# auv_add_gtest(NAME name SOURCES ... [LIBS ...] [LABELS ...] [ENV ...])
# One GoogleTest executable; its tests are discovered one by one (gtest_discover_tests), so ctest
# reports and filters each TEST() on its own. In cross builds the tests run through
# CMAKE_CROSSCOMPILING_EMULATOR (qemu-user).
function(auv_add_gtest)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS;LABELS;ENV" ${ARGN})
  if(NOT TARGET GTest::gtest)
    find_package(GTest REQUIRED)
  endif()
  include(GoogleTest)
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  auv_warnings(${ARG_NAME})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  set(_labels unit)
  if(ARG_LABELS)
    set(_labels ${ARG_LABELS})
  endif()
  if("unit" IN_LIST _labels)
    set_property(GLOBAL APPEND PROPERTY AUV_UNIT_TEST_TARGETS ${ARG_NAME})
  endif()
  gtest_discover_tests(${ARG_NAME}
    DISCOVERY_MODE PRE_TEST
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${_labels}" ENVIRONMENT "${ARG_ENV}")
  # An executable missing at test time: GoogleTest's placeholder <name>_NOT_BUILT gets the suite's
  # labels (so `ctest -L unit` runs it) and the executable as a required file (so it fails as
  # "Not Run", naming the missing file), instead of being dropped by a label filter unseen.
  set(_not_built ${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}_not_built.cmake)
  file(GENERATE OUTPUT ${_not_built} CONTENT
"if(NOT EXISTS [==[$<TARGET_FILE:${ARG_NAME}>]==])
  set_tests_properties(${ARG_NAME}_NOT_BUILT PROPERTIES LABELS [==[${_labels}]==]
    REQUIRED_FILES [==[$<TARGET_FILE:${ARG_NAME}>]==])
endif()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${_not_built})
endfunction()

# auv_unit_test_uses(TARGET...): executables a `unit` test's script runs (auv_host_runnable), so
# the target auv-unit-tests builds them with the unit-test executables.
function(auv_unit_test_uses)
  set_property(GLOBAL APPEND PROPERTY AUV_UNIT_TEST_TARGETS ${ARGN})
endfunction()

# auv-unit-tests: every executable `ctest -L unit` runs (the unit GoogleTest suites and the tools
# of auv_unit_test_uses), made when the top-level directory is done. The debug-asan build preset
# builds only this target.
function(_auv_make_unit_tests_target)
  get_property(_targets GLOBAL PROPERTY AUV_UNIT_TEST_TARGETS)
  if(_targets)
    list(REMOVE_DUPLICATES _targets)
    add_custom_target(auv-unit-tests DEPENDS ${_targets})
  else()
    add_custom_target(auv-unit-tests)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL _auv_make_unit_tests_target)

# Cross builds: the host's libgtest is x86-64, so GoogleTest is compiled for the target from the
# sources Debian's libgtest-dev ships, under the same target names FindGTest gives on the host
# (GTest::gtest, GTest::gtest_main, GTest::gmock, GTest::gmock_main). SYSTEM keeps its headers out
# of the project's warnings-as-errors; EXCLUDE_FROM_ALL builds only what a test links.
if(CMAKE_CROSSCOMPILING AND AUV_BUILD_TESTS AND NOT TARGET GTest::gtest)
  set(AUV_GTEST_SOURCE_DIR /usr/src/googletest CACHE PATH
      "GoogleTest sources built for the target in cross builds (Debian: libgtest-dev)")
  if(NOT EXISTS ${AUV_GTEST_SOURCE_DIR}/CMakeLists.txt)
    message(FATAL_ERROR "No GoogleTest sources in ${AUV_GTEST_SOURCE_DIR}: install libgtest-dev "
                        "(toolchain/setup-host.sh) or set AUV_GTEST_SOURCE_DIR")
  endif()
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  set(BUILD_GMOCK ON CACHE BOOL "" FORCE)
  add_subdirectory(${AUV_GTEST_SOURCE_DIR} ${CMAKE_BINARY_DIR}/_deps/googletest EXCLUDE_FROM_ALL SYSTEM)
  foreach(_auv_gt gtest gtest_main gmock gmock_main)
    if(NOT TARGET GTest::${_auv_gt})  # googletest >= 1.11 defines these aliases itself
      add_library(GTest::${_auv_gt} ALIAS ${_auv_gt})
    endif()
  endforeach()
endif()

# AUV_STATIC_FIRMWARE: link the vehicle executables listed in AUV_STATIC_TARGETS (default auv-fw)
# fully statically, so one file is all the vehicle computer needs, whatever its glibc. On by
# default in cross builds. The link options are applied when the top-level directory is done,
# so it works whichever CMakeLists.txt defines the target; a listed target that does not exist
# is reported, not silently ignored.
if(CMAKE_CROSSCOMPILING)
  set(_auv_static_default ON)
else()
  set(_auv_static_default OFF)
endif()
option(AUV_STATIC_FIRMWARE "Link the vehicle executables (AUV_STATIC_TARGETS) with -static"
       ${_auv_static_default})
set(AUV_STATIC_TARGETS auv-fw CACHE STRING "Executables AUV_STATIC_FIRMWARE links statically")
function(_auv_apply_static_firmware)
  foreach(_tgt IN LISTS AUV_STATIC_TARGETS)
    if(TARGET ${_tgt})
      target_link_options(${_tgt} PRIVATE -static)
      message(STATUS "AUV_STATIC_FIRMWARE: ${_tgt} is linked statically")
    else()
      message(STATUS "AUV_STATIC_FIRMWARE: no target ${_tgt} in this build (nothing to link statically)")
    endif()
  endforeach()
endfunction()
if(AUV_STATIC_FIRMWARE)
  cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL _auv_apply_static_firmware)
endif()

# auv_host_runnable(VAR TARGET): sets VAR to a program that runs executable TARGET on the build
# machine, for tests whose scripts (Python, sh) exec a project binary themselves. Native builds:
# $<TARGET_FILE:TARGET>. Cross builds: a generated two-line sh wrapper that runs it through
# CMAKE_CROSSCOMPILING_EMULATOR (qemu-user), because a script's exec() of a target binary fails
# with "Exec format error" (ctest applies the emulator only to a test's own COMMAND).
#   auv_host_runnable(_dump auv-protocol-dump)
#   add_test(NAME x COMMAND python3 check.py ${_dump})
function(auv_host_runnable var target)
  if(NOT TARGET ${target})
    message(FATAL_ERROR "auv_host_runnable: no target '${target}'")
  endif()
  if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
    set(_emu "")
    foreach(_arg IN LISTS CMAKE_CROSSCOMPILING_EMULATOR)
      string(APPEND _emu "'${_arg}' ")
    endforeach()
    set(_wrapper ${CMAKE_BINARY_DIR}/auv-host-runnable/${target})
    # One wrapper per target, whichever folders ask for it (tests/protocol and tests/tools both
    # run auv-protocol-dump): a second file(GENERATE) of the same output is a configure error.
    get_property(_made GLOBAL PROPERTY AUV_HOST_RUNNABLE_${target})
    if(_made)
      set(${var} ${_wrapper} PARENT_SCOPE)
      return()
    endif()
    set_property(GLOBAL PROPERTY AUV_HOST_RUNNABLE_${target} TRUE)
    file(GENERATE OUTPUT ${_wrapper}
         CONTENT "#!/bin/sh\n# Generated by auv_host_runnable(): ${target} under qemu-user.\nexec ${_emu}'$<TARGET_FILE:${target}>' \"$@\"\n"
         FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                          WORLD_READ WORLD_EXECUTE)
    set(${var} ${_wrapper} PARENT_SCOPE)
  else()
    set(${var} $<TARGET_FILE:${target}> PARENT_SCOPE)
  endif()
endfunction()

# auv_add_vcan_test(NAME name COMMAND cmd [args...] [::: cmd [args...]]... [TIMEOUT s])
# One ctest test (label vcan) that runs the commands against a real vcan0 through
# tests/vcan/run-vcan-tests.sh: on this host if its kernel has CAN, else in the QEMU guest
# (docs/testing.md). All commands of one test share one guest boot (about 8 s per boot);
# separate tests boot separately and never at once (RESOURCE_LOCK auv_vcan_guest). The guest's own
# timeout is 30 s under the test's (default 900 s), so a hang is reported by the harness.
# Generator expressions ($<TARGET_FILE:tgt>) are allowed in COMMAND. Does nothing when
# AUV_VCAN_TESTS is OFF. Usable from any directory, e.g.
#   auv_add_vcan_test(NAME vcan.firmware_e2e COMMAND e2e.sh $<TARGET_FILE:auv-fw>)
#   auv_add_vcan_test(NAME vcan.all COMMAND $<TARGET_FILE:a> ::: $<TARGET_FILE:b>)
set(AUV_VCAN_RUNNER ${CMAKE_CURRENT_LIST_DIR}/../../tests/vcan/run-vcan-tests.sh)
cmake_path(NORMAL_PATH AUV_VCAN_RUNNER)
function(auv_add_vcan_test)
  if(NOT AUV_VCAN_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "COMMAND" ${ARGN})
  if(NOT ARG_NAME OR NOT ARG_COMMAND)
    message(FATAL_ERROR "auv_add_vcan_test: NAME and COMMAND are required")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 900)
  endif()
  if(ARG_TIMEOUT LESS 60)
    message(FATAL_ERROR "auv_add_vcan_test(${ARG_NAME}): TIMEOUT ${ARG_TIMEOUT} s is shorter than a guest boot needs (60 s minimum)")
  endif()
  add_test(NAME ${ARG_NAME} COMMAND ${AUV_VCAN_RUNNER} ${ARG_COMMAND}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  math(EXPR _guest_timeout "${ARG_TIMEOUT} - 30")
  set_tests_properties(${ARG_NAME} PROPERTIES
    LABELS vcan
    TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "AUV_GUEST_TIMEOUT_S=${_guest_timeout}"
    # Two guests at once would oversubscribe the 2-core build machines and slow each other.
    RESOURCE_LOCK auv_vcan_guest)
endfunction()

# auv_forbid_link(TARGET FORBIDDEN...): fails the configure step when TARGET reaches any FORBIDDEN
# target through its link libraries, directly or transitively (docs/architecture.md: the
# dependency arrows point one way). Targets that do not exist (a switched-off folder) pass.
function(auv_forbid_link target)
  if(NOT TARGET ${target})
    return()
  endif()
  set(_seen "")
  set(_todo ${target})
  while(_todo)
    list(POP_FRONT _todo _t)
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" _t "${_t}")
    if(_t IN_LIST _seen OR NOT TARGET ${_t})
      continue()
    endif()
    list(APPEND _seen ${_t})
    if(_t IN_LIST ARGN)
      message(FATAL_ERROR "${target} links ${_t}, against docs/architecture.md")
    endif()
    get_target_property(_imported ${_t} IMPORTED)
    if(_imported)
      continue()
    endif()
    get_target_property(_libs ${_t} LINK_LIBRARIES)
    get_target_property(_ilibs ${_t} INTERFACE_LINK_LIBRARIES)
    foreach(_l IN LISTS _libs _ilibs)
      if(_l AND NOT _l MATCHES "-NOTFOUND$")
        list(APPEND _todo ${_l})
      endif()
    endforeach()
  endwhile()
endfunction()
