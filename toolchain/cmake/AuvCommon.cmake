# Project-wide compile settings and the one test helper every library uses.
include_guard(GLOBAL)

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
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  auv_warnings(${ARG_NAME})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  set(_labels unit)
  if(ARG_LABELS)
    set(_labels ${ARG_LABELS})
  endif()
  gtest_discover_tests(${ARG_NAME}
    DISCOVERY_MODE PRE_TEST
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${_labels}" ENVIRONMENT "${ARG_ENV}")
endfunction()
