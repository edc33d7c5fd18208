# Firmware unit and integration tests.
auv_add_gtest(NAME auv_firmware_unit_tests
  SOURCES
    sensor_frontend_test.cpp
    mode_manager_test.cpp
    vehicle_core_test.cpp
    config_test.cpp
    fault_matrix_test.cpp
    can_adapter_test.cpp
    command_authority_test.cpp
    command_flood_test.cpp
    link_check_rate_test.cpp
    nav_filter_test.cpp
    nav_horizon_test.cpp
    nav_prediction_test.cpp
    nav_fusion_test.cpp
    nav_output_predictor_test.cpp
    fusion_horizon_test.cpp
    realtime_test.cpp
    time_base_test.cpp
    thruster_model_test.cpp
    bus_trust_test.cpp
  LIBS auv_firmware)

# The navigation filter's acceptance bounds through the firmware and the simulator's CAN node
# (the one-process SITL run, sitl/).
if(TARGET auv_sitl)
  auv_add_gtest(NAME auv_nav_closed_loop_tests
    SOURCES nav_closed_loop_test.cpp
    LIBS auv_sitl
    LABELS integration)
  target_compile_definitions(auv_nav_closed_loop_tests PRIVATE
    AUV_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim_host/scenarios")
endif()

# Separate executable: auv_test_support replaces the global allocation functions.
auv_add_gtest(NAME auv_firmware_alloc_tests
  SOURCES alloc_free_test.cpp
  LIBS auv_firmware auv_test_support)

# auv-fw's exit codes before it opens a bus: --help 0, bad command lines and configs 2 (with the
# reason), an interface that cannot be opened 1 (tests/firmware/check_fw_exit_codes.sh).
auv_host_runnable(_auv_fw auv-fw)
auv_unit_test_uses(auv-fw)
add_test(NAME firmware_exit_codes
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_fw_exit_codes.sh ${_auv_fw}
          ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml ${CMAKE_CURRENT_BINARY_DIR}/fw_exit_codes)
set_tests_properties(firmware_exit_codes PROPERTIES LABELS "unit")

# End to end on a real vcan0 (label vcan): two processes in lock-step, one-process/two-process
# determinism, canplayer replay, a real-time run. Runs through tests/vcan/run-vcan-tests.sh (in
# the QEMU guest where this host has no CAN), with the same properties as auv_add_vcan_test.
if(AUV_VCAN_TESTS AND TARGET auv-sim AND TARGET auv_sim_can)
  add_test(NAME vcan.firmware_e2e
    COMMAND ${PROJECT_SOURCE_DIR}/tests/vcan/run-vcan-tests.sh
            ${CMAKE_CURRENT_SOURCE_DIR}/vcan_e2e.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim>
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(vcan.firmware_e2e PROPERTIES
    LABELS vcan TIMEOUT 900 ENVIRONMENT "AUV_GUEST_TIMEOUT_S=870" RESOURCE_LOCK auv_vcan_guest)
endif()

# The time base on a real vcan0: auv-fw in real time as the TimeSync master, auv-sim following
# it with its clock 7.3 s off and a DVL that cannot follow (stamped on reception by auv-fw).
if(TARGET auv-sim AND TARGET auv_sim_can)
  auv_add_vcan_test(NAME vcan.timesync
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_timesync.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim>
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
            ${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml
    TIMEOUT 300)
endif()

# The fault matrix's bus subset on a real vcan0 (label vcan): a cangen flood, bad-CRC and replayed
# frames with cansend, a valid stray Sync, and the clean stop (docs/firmware.md, "Fault matrix").
if(TARGET auv-sim AND TARGET auv_sim_can)
  auv_add_vcan_test(NAME vcan.faults
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_faults.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim>
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
    TIMEOUT 400)
endif()

# The simulator's CAN node (host only), alone and in the one-process SITL run.
if(TARGET auv_sitl)
  auv_add_gtest(NAME auv_sim_can_node_tests
    SOURCES sim_can_node_test.cpp
    LIBS auv_sitl)
  target_compile_definitions(auv_sim_can_node_tests PRIVATE
    AUV_TEST_SCENARIO="${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml")
endif()

# The one-process `auv-sim can` run: truth and estimate in can_steps.csv, estimation and NEES
# metrics, the direct-loop comparison and the feasibility in the summary (runs auv-sim too).
if(TARGET auv_sitl AND TARGET auv-sim)
  auv_add_gtest(NAME auv_sim_can_run_tests
    SOURCES can_run_test.cpp
    LIBS auv_sitl
    LABELS integration)
  add_dependencies(auv_sim_can_run_tests auv-sim)
  target_compile_definitions(auv_sim_can_run_tests PRIVATE
    AUV_SIM_EXE="$<TARGET_FILE:auv-sim>"
    AUV_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim_host/scenarios"
    AUV_FW_CONFIG_DIR="${PROJECT_SOURCE_DIR}/firmware/config")
endif()

# `auv-sim can --set node.* / fw.*`, the honest scores (from the firmware's own start) and the
# sweep's CAN runner (runner = "can": sitl's runner in sim_host's sweep).
if(TARGET auv_sitl)
  auv_add_gtest(NAME auv_can_sweep_tests
    SOURCES can_sweep_test.cpp
    LIBS auv_sitl
    LABELS integration)
  target_compile_definitions(auv_can_sweep_tests PRIVATE
    AUV_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim_host/scenarios")
endif()

# The operator console on a real vcan0 (label vcan): auv-fw and auv-sim in real time, the
# simulator's scripted topside off; auv-topside alone arms, starts, holds and disarms, and its
# refusals exit 1 with a message (docs/hal.md, "auv-topside").
if(AUV_VCAN_TESTS AND TARGET auv-sim AND TARGET auv_sim_can AND TARGET auv-topside)
  auv_add_vcan_test(NAME vcan.topside_bench
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_topside.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim> $<TARGET_FILE:auv-topside> $<TARGET_FILE:auv-can-decode>
            ${PROJECT_SOURCE_DIR}/tools/can/auv_plot.py ${PROJECT_SOURCE_DIR}/protocol/auv.dbc
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
            ${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml
    TIMEOUT 600)
  # docs/deploy.md, "Operating the bench, step by step", as written: every auv-topside command
  # accepted first time, firmware rx_reject 0 through the session and a firmware restart.
  auv_add_vcan_test(NAME vcan.bench_procedure
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_bench_procedure.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim> $<TARGET_FILE:auv-topside> $<TARGET_FILE:auv-can-decode>
            ${PROJECT_SOURCE_DIR}/tools/can/auv_plot.py ${PROJECT_SOURCE_DIR}/protocol/auv.dbc
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
            ${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml
    TIMEOUT 1800)
endif()

# The simulator as a bench plant (docs/deploy.md, "3. Hardware-in-the-loop bench"): the free surface, arming after ten minutes, the
# streamed rows' scores, and an hour of the real-time plant loop with no allocation per tick and
# flat resident memory (auv_test_support counts the allocations).
if(TARGET auv_sitl)
  auv_add_gtest(NAME auv_bench_plant_tests
    SOURCES bench_plant_test.cpp
    LIBS auv_sitl auv_test_support
    LABELS integration)
  target_compile_definitions(auv_bench_plant_tests PRIVATE
    AUV_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim_host/scenarios")
endif()

# The bench plant on a real vcan0 (label vcan): `auv-sim can --realtime --bench` against auv-fw
# runs past its scenario's end and, stopped by SIGINT, writes a finite-RMS summary, one CSV row
# per step and its traffic log into --out (tests/firmware/vcan_bench.sh).
if(AUV_VCAN_TESTS AND TARGET auv-sim AND TARGET auv_sim_can)
  auv_add_vcan_test(NAME vcan.bench_plant
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_bench.sh $<TARGET_FILE:auv-fw>
            $<TARGET_FILE:auv-sim>
            ${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml
            ${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml
            ${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml
    TIMEOUT 300)
endif()

# The in-process random flood: 10^6 random frames on the firmware's receive IDs during armed
# tracking in the one-process lock-step run, compared step by step with the clean run
# (docs/testing.md, "The in-process random flood").
if(TARGET auv_sitl)
  auv_add_gtest(NAME auv_random_flood_tests
    SOURCES random_flood_test.cpp
    LIBS auv_sitl
    LABELS integration)
  target_compile_definitions(auv_random_flood_tests PRIVATE
    AUV_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim_host/scenarios")
endif()

# Diagnostics of the in-process random flood (not a test): tests/firmware/flood_trace.cpp.
if(TARGET auv_sitl)
  add_executable(auv_flood_trace flood_trace.cpp)
  target_link_libraries(auv_flood_trace PRIVATE auv_sitl GTest::gtest)
  target_compile_definitions(auv_flood_trace PRIVATE
    AUV_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim_host/scenarios")
endif()
