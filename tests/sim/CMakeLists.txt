# tests/sim/: the host plant simulator: plant against closed forms, disturbances, scenario
# parsing, the auv-sim CLI, determinism and closed-loop tracking bounds.
if(NOT AUV_BUILD_SIM)
  return()
endif()

auv_add_gtest(NAME test_sim_plant
  SOURCES plant_test.cpp disturbance_test.cpp measurement_test.cpp metrics_test.cpp
  LIBS auv_sim)

auv_add_gtest(NAME test_sim_scenario
  SOURCES scenario_test.cpp
  LIBS auv_sim)
target_compile_definitions(test_sim_scenario PRIVATE
  AUV_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/scenarios")

auv_add_gtest(NAME test_sim_closed_loop
  SOURCES closed_loop_test.cpp
  LIBS auv_sim
  LABELS integration)
target_compile_definitions(test_sim_closed_loop PRIVATE
  AUV_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/scenarios")

auv_add_gtest(NAME test_sim_cli
  SOURCES cli_test.cpp
  LIBS auv_sim
  LABELS integration)
add_dependencies(test_sim_cli auv-sim)
target_compile_definitions(test_sim_cli PRIVATE
  AUV_SIM_EXE="$<TARGET_FILE:auv-sim>"
  AUV_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/scenarios"
  AUV_FW_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/config")

# Reference feasibility through the vehicle description's allocation (vehicle/, as the firmware).
auv_add_gtest(NAME test_sim_feasibility
  SOURCES feasibility_test.cpp
  LIBS auv_sim auv_test_support)
target_compile_definitions(test_sim_feasibility PRIVATE
  AUV_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/scenarios"
  AUV_FW_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/config")

# The docs/results.md generator's pieces (summary parser, generated configs, the acceptance-bound marks)
# and the estimate-vs-truth plotter, on fixtures: no auv-sim run (tests/sim/check_make_results.py).
add_test(NAME sim_make_results_pieces
  COMMAND ${AUV_SIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_make_results.py
          ${CMAKE_CURRENT_BINARY_DIR}/make_results_check)
set_tests_properties(sim_make_results_pieces PROPERTIES LABELS "unit"
  ENVIRONMENT "MPLBACKEND=Agg;MPLCONFIGDIR=${CMAKE_CURRENT_BINARY_DIR}/make_results_check/mpl")

# auv-sim sweep (docs/simulator.md, "Sweeps"): spec parsing and expansion (unit), and the command itself:
# results equal to `auv-sim run`, resume after SIGKILL, the job list under GNU parallel.
auv_add_gtest(NAME test_sim_sweep_spec
  SOURCES sweep_spec_test.cpp
  LIBS auv_sim)
target_compile_definitions(test_sim_sweep_spec PRIVATE
  AUV_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/scenarios")

auv_add_gtest(NAME test_sim_sweep_cli
  SOURCES sweep_cli_test.cpp
  LABELS integration)
add_dependencies(test_sim_sweep_cli auv-sim)
target_compile_definitions(test_sim_sweep_cli PRIVATE
  AUV_SIM_EXE="$<TARGET_FILE:auv-sim>"
  AUV_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/scenarios"
  AUV_SIM_SWEEP_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/sweeps"
  AUV_FW_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/config/auv-fw.toml"
  AUV_NODE_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/../../sim_host/can_node/config/sensors_default.toml")
if(TARGET auv_sim_can)  # auv-sim has the CAN runner of runner = "can" sweeps
  target_compile_definitions(test_sim_sweep_cli PRIVATE AUV_SIM_HAVE_CAN_NODE=1)
endif()

# Sweeps on a real cluster (docs/simulator.md, "Sweeps on a real cluster, from a bare Debian 12 machine"): a single-node Slurm (munged, slurmctld, slurmd as
# root in a temporary folder, loopback ports of its own) runs a small `--emit-jobs` array with
# `sbatch --wait`, and GNU parallel the same list; both assembled results.csv must equal the
# in-process sweep. Label `cluster`; skipped (exit 77, the reason printed) when not root or the
# packages are missing (toolchain/setup-host.sh installs slurm-wlm and munge).
if(NOT CMAKE_CROSSCOMPILING)
  add_test(NAME sim_sweep_slurm_array
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep.sh $<TARGET_FILE:auv-sim>
            ${CMAKE_CURRENT_SOURCE_DIR}/../..)
  set_tests_properties(sim_sweep_slurm_array PROPERTIES LABELS "cluster" TIMEOUT 180
    SKIP_RETURN_CODE 77 RESOURCE_LOCK auv_slurm)
endif()
