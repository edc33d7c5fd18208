# Unit tests of control/ (label unit). test_control: the laws, references, GSTA, TDE, config.
# test_control_alloc: proves that every controller step is allocation-free; it compiles the
# control sources itself with EIGEN_RUNTIME_NO_MALLOC and assertions on, so Eigen's own malloc
# guard is live inside the library code, not only in the test file.
if(NOT TARGET auv_test_support)
  add_subdirectory(../support support)
endif()

auv_add_gtest(NAME test_control
  SOURCES
    kinematics_test.cpp
    reference_test.cpp
    gsta_test.cpp
    tde_test.cpp
    timestamped_ring_test.cpp
    controllers_test.cpp
    config_test.cpp
  LIBS auv_control auv_test_support
  LABELS unit)

get_target_property(_auv_control_sources auv_control SOURCES)
auv_add_gtest(NAME test_control_alloc
  SOURCES alloc_test.cpp ${_auv_control_sources}
  LIBS auv_test_support
  LABELS unit)
target_include_directories(test_control_alloc PRIVATE ${PROJECT_SOURCE_DIR}/control/include)
target_compile_definitions(test_control_alloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)
# eigen_assert must be live for set_is_malloc_allowed(false) to catch anything.
target_compile_options(test_control_alloc PRIVATE -UNDEBUG)

# tools/auv-gains (docs/control.md, "15. Gain design with a certificate"): the LMI design's certificate re-checked independently with numpy,
# infeasible and bad requests refused (exit 2), and the designed gains stable in every shipped
# spiral scenario through auv-sim (needs python3-numpy and python3-cvxopt: toolchain/setup-host.sh).
if(TARGET auv-sim)
  add_test(NAME gains_design_certificate
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_gains_certificate.py
            ${PROJECT_SOURCE_DIR}/tools/auv-gains $<TARGET_FILE:auv-sim>
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
            ${CMAKE_CURRENT_BINARY_DIR}/gains_check ${PROJECT_SOURCE_DIR}/tools/certificates)
  set_tests_properties(gains_design_certificate PROPERTIES LABELS "integration")
endif()
