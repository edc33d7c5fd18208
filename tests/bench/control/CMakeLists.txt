# bench_control: Google Benchmark timings of one controller step and of the references.
# control_step_driver: a tiny executable doing N steps of one law, for instruction counts with
#   valgrind --tool=callgrind --toggle-collect='*TrackingController::update*' (docs/control.md).
if(NOT TARGET auv_test_support)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/support ${CMAKE_BINARY_DIR}/tests/support_bench)
endif()

add_library(auv_bench_control_inputs STATIC bench_inputs.cpp)
target_link_libraries(auv_bench_control_inputs PUBLIC auv_control auv_test_support)
auv_warnings(auv_bench_control_inputs)

add_executable(bench_control bench_control.cpp)
target_link_libraries(bench_control PRIVATE auv_bench_control_inputs benchmark::benchmark)
auv_warnings(bench_control)

add_executable(control_step_driver control_step_driver.cpp)
target_link_libraries(control_step_driver PRIVATE auv_bench_control_inputs)
auv_warnings(control_step_driver)

# control_tuning_sweep mu|pid|tde: the closed-loop sweeps behind the default gains.
add_executable(control_tuning_sweep control_tuning_sweep.cpp)
target_link_libraries(control_tuning_sweep PRIVATE auv_control auv_test_support)
auv_warnings(control_tuning_sweep)
