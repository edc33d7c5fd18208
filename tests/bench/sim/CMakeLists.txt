# bench_sim: the plant step and a whole lock-step scenario with its output files.
if(NOT AUV_BUILD_SIM)
  return()
endif()
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE auv_sim benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(bench_sim PRIVATE
  AUV_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../../sim_host/scenarios")
auv_warnings(bench_sim)
