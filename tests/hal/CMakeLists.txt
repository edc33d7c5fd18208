# hal/ unit tests, the DBC agreement check and the decode-tool checks.
auv_add_gtest(NAME test_hal
  SOURCES test_protocol.cpp test_authority.cpp test_link_receiver.cpp test_virtual_bus.cpp test_candump_log.cpp
          test_clock.cpp test_socketcan_host.cpp test_realtime.cpp test_time_sync.cpp test_spsc_ring.cpp
          test_candump_parse.cpp test_text_file.cpp test_log_thread.cpp test_protocol_golden.cpp
          test_protocol_controller_ids.cpp test_stop_signal.cpp
  LIBS auv_hal auv_control)
target_compile_definitions(test_hal PRIVATE AUV_DOCS_LOGS_DIR="${PROJECT_SOURCE_DIR}/docs/logs")

# Debian's python3 (with python3-canmatrix and python3-can), not a pyenv or venv shim.
find_program(AUV_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT AUV_SYSTEM_PYTHON3)
  find_program(AUV_SYSTEM_PYTHON3 NAMES python3 REQUIRED)
endif()

# The scripts below exec these tools themselves: in cross builds through qemu-user wrappers.
auv_host_runnable(_auv_protocol_dump auv-protocol-dump)
auv_host_runnable(_auv_can_traffic auv-can-traffic)
auv_host_runnable(_auv_can_decode auv-can-decode)
auv_unit_test_uses(auv-protocol-dump auv-can-traffic auv-can-decode)

# docs/auv.dbc is the single source of the wire protocol: the checked-in generated header must be
# what hal/gen/generate_protocol.py makes of it (run it after editing the DBC; docs/protocol.md).
add_test(NAME hal_protocol_generated_is_current
  COMMAND ${AUV_SYSTEM_PYTHON3} ${PROJECT_SOURCE_DIR}/hal/gen/generate_protocol.py
          ${PROJECT_SOURCE_DIR}/docs/auv.dbc
          ${PROJECT_SOURCE_DIR}/hal/include/auv/hal/protocol_messages.hpp --check)
set_tests_properties(hal_protocol_generated_is_current PROPERTIES LABELS "unit")

# The generator refuses a DBC it cannot map (swapped CppField, missing CppType, wrong DataId,
# IDs of one table with different signals, differing enum names), naming the problem.
add_test(NAME hal_protocol_generator_refuses_unmappable_dbc
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_generator_refuses.py
          ${PROJECT_SOURCE_DIR}/hal/gen/generate_protocol.py ${PROJECT_SOURCE_DIR}/docs/auv.dbc)
set_tests_properties(hal_protocol_generator_refuses_unmappable_dbc PROPERTIES LABELS "unit")

# The golden frames test_hal compares against are what tests/hal/make_golden_frames.py computes
# from the DBC alone (canmatrix, python-can): regenerate them after a deliberate wire change.
add_test(NAME hal_protocol_golden_frames_current
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/make_golden_frames.py
          ${PROJECT_SOURCE_DIR}/docs/auv.dbc ${CMAKE_CURRENT_SOURCE_DIR}/golden_frames.inc --check)
set_tests_properties(hal_protocol_golden_frames_current PROPERTIES LABELS "unit")

# The DBC documents every message, signal and enumerated value, and the running codec's sample
# frames decode through canmatrix to the same values (tests/hal/check_dbc.py).
add_test(NAME hal_dbc_matches_codec
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_dbc.py
          ${PROJECT_SOURCE_DIR}/docs/auv.dbc ${_auv_protocol_dump})
set_tests_properties(hal_dbc_matches_codec PROPERTIES LABELS "unit")

# The decode tool flags exactly the faults the traffic generator injects, one per reason.
add_test(NAME hal_decode_tool_flags_each_fault
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_decode_tool.sh ${_auv_can_traffic}
          ${_auv_can_decode} ${CMAKE_CURRENT_BINARY_DIR}/decode_tool)
set_tests_properties(hal_decode_tool_flags_each_fault PROPERTIES LABELS "unit")

# auv-can-decode --signals: rows bounded across a long silence, no overflow at the end of the
# time scale, SIGTERM honoured.
add_test(NAME hal_decode_signals_bounded
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_decode_signals.sh ${_auv_can_decode}
          ${CMAKE_CURRENT_BINARY_DIR}/decode_signals)
set_tests_properties(hal_decode_signals_bounded PROPERTIES LABELS "unit" TIMEOUT 120)

# python-can reads the recorded sample log, canmatrix decodes it with the DBC, and both agree
# with auv-can-decode frame by frame.
add_test(NAME hal_python_can_decodes_sample_log
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/decode_with_python_can.py
          ${PROJECT_SOURCE_DIR}/docs/logs/sample.log ${PROJECT_SOURCE_DIR}/docs/auv.dbc
          --check ${_auv_can_decode} --quiet)
set_tests_properties(hal_python_can_decodes_sample_log PROPERTIES LABELS "unit")

# The same for the candump -L capture recorded on a real vcan0 in the QEMU guest
# (tests/vcan/cases/record-capture.sh).
add_test(NAME hal_python_can_decodes_vcan_capture
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/decode_with_python_can.py
          ${PROJECT_SOURCE_DIR}/docs/logs/vcan0-capture.log ${PROJECT_SOURCE_DIR}/docs/auv.dbc
          --check ${_auv_can_decode} --quiet)
set_tests_properties(hal_python_can_decodes_vcan_capture PROPERTIES LABELS "unit")

# Log export and plots: auv-can-decode --csv / --signals round-trip with its text decode, and
# auv-plot --png draws exactly the accepted frames' values (tests/hal/check_plot_and_csv.py).
foreach(_log sample vcan0-capture)
  add_test(NAME hal_plot_and_csv_${_log}
    COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_plot_and_csv.py
            ${PROJECT_SOURCE_DIR}/docs/logs/${_log}.log ${PROJECT_SOURCE_DIR}/docs/auv.dbc
            ${_auv_can_decode} ${PROJECT_SOURCE_DIR}/hal/tools/auv_plot.py
            ${CMAKE_CURRENT_BINARY_DIR}/plot_and_csv_${_log})
  set_tests_properties(hal_plot_and_csv_${_log} PROPERTIES LABELS "unit" ENVIRONMENT "MPLBACKEND=Agg")
endforeach()

# The operator console's library on a virtual bus against a scripted firmware (counters, command
# results from CommandReply, heartbeat coexistence, restart notice, stale and clipped marks).
auv_add_gtest(NAME test_topside_console
  SOURCES test_topside_console.cpp
  LIBS auv_topside)

# auv-topside's usage errors exit 2 and an interface that cannot be opened exits 1 with a
# message (on this host without CAN too); its bus behaviour is tested in the vcan guest
# (vcan.topside_bench, tests/firmware/vcan_topside.sh).
auv_host_runnable(_auv_topside auv-topside)
auv_unit_test_uses(auv-topside)
add_test(NAME hal_topside_exit_codes
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_topside_cli.sh ${_auv_topside})
set_tests_properties(hal_topside_exit_codes PROPERTIES LABELS "unit")

# Exit codes of the log tools: 0 ok, 1 run-time failure, 2 bad input (CLI parse errors, garbage,
# binary, truncated or unreadable logs, directories), with and without --fail-on-reject.
add_test(NAME hal_tool_exit_codes
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_exit_codes.sh ${_auv_can_decode} ${_auv_can_traffic}
          ${_auv_protocol_dump} ${CMAKE_CURRENT_BINARY_DIR}/exit_codes)
set_tests_properties(hal_tool_exit_codes PROPERTIES LABELS "unit")

# The schema-driven config layer and the shared controller/vehicle/trajectory tables.
auv_add_gtest(NAME test_config_schema
  SOURCES test_config_schema.cpp
  LIBS auv_hal_config auv_vehicle)
target_compile_definitions(test_config_schema PRIVATE
  AUV_TEST_FW_TOML="${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml"
  AUV_TEST_NODE_TOML="${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml"
  AUV_TEST_SCENARIO_TOML="${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml")
