# tools/ checks: the log tools' decode, fault flags, exit codes, CSV and plots against python-can
# and canmatrix, and the operator console's library and command line.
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


# The decode tool flags exactly the faults the traffic generator injects, one per reason.
add_test(NAME tools_decode_tool_flags_each_fault
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_decode_tool.sh ${_auv_can_traffic}
          ${_auv_can_decode} ${CMAKE_CURRENT_BINARY_DIR}/decode_tool)
set_tests_properties(tools_decode_tool_flags_each_fault PROPERTIES LABELS "unit")

# auv-can-decode --signals: rows bounded across a long silence, no overflow at the end of the
# time scale, SIGTERM honoured.
add_test(NAME tools_decode_signals_bounded
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_decode_signals.sh ${_auv_can_decode}
          ${CMAKE_CURRENT_BINARY_DIR}/decode_signals)
set_tests_properties(tools_decode_signals_bounded PROPERTIES LABELS "unit" TIMEOUT 120)

# python-can reads the recorded sample log, canmatrix decodes it with the DBC, and both agree
# with auv-can-decode frame by frame.
add_test(NAME tools_python_can_decodes_sample_log
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/decode_with_python_can.py
          ${PROJECT_SOURCE_DIR}/docs/logs/sample.log ${PROJECT_SOURCE_DIR}/protocol/auv.dbc
          --check ${_auv_can_decode} --quiet)
set_tests_properties(tools_python_can_decodes_sample_log PROPERTIES LABELS "unit")

# The same for the candump -L capture recorded on a real vcan0 in the QEMU guest
# (tests/vcan/cases/record-capture.sh).
add_test(NAME tools_python_can_decodes_vcan_capture
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/decode_with_python_can.py
          ${PROJECT_SOURCE_DIR}/docs/logs/vcan0-capture.log ${PROJECT_SOURCE_DIR}/protocol/auv.dbc
          --check ${_auv_can_decode} --quiet)
set_tests_properties(tools_python_can_decodes_vcan_capture PROPERTIES LABELS "unit")

# Log export and plots: auv-can-decode --csv / --signals round-trip with its text decode, and
# auv-plot --png draws exactly the accepted frames' values (tests/tools/check_plot_and_csv.py).
foreach(_log sample vcan0-capture)
  add_test(NAME tools_plot_and_csv_${_log}
    COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_plot_and_csv.py
            ${PROJECT_SOURCE_DIR}/docs/logs/${_log}.log ${PROJECT_SOURCE_DIR}/protocol/auv.dbc
            ${_auv_can_decode} ${PROJECT_SOURCE_DIR}/tools/can/auv_plot.py
            ${CMAKE_CURRENT_BINARY_DIR}/plot_and_csv_${_log})
  set_tests_properties(tools_plot_and_csv_${_log} PROPERTIES LABELS "unit" ENVIRONMENT "MPLBACKEND=Agg")
endforeach()

# The operator console's library on a virtual bus against a scripted firmware (counters, command
# results from CommandReply, heartbeat coexistence, restart notice, stale and clipped marks).
auv_add_gtest(NAME test_topside_console
  SOURCES topside_console_test.cpp
  LIBS auv_topside)

# auv-topside's usage errors exit 2 and an interface that cannot be opened exits 1 with a
# message (on this host without CAN too); its bus behaviour is tested in the vcan guest
# (vcan.topside_bench, tests/firmware/vcan_topside.sh).
auv_host_runnable(_auv_topside auv-topside)
auv_unit_test_uses(auv-topside)
add_test(NAME tools_topside_exit_codes
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_topside_cli.sh ${_auv_topside})
set_tests_properties(tools_topside_exit_codes PROPERTIES LABELS "unit")

# Exit codes of the log tools: 0 ok, 1 run-time failure, 2 bad input (CLI parse errors, garbage,
# binary, truncated or unreadable logs, directories), with and without --fail-on-reject.
add_test(NAME tools_exit_codes
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_exit_codes.sh ${_auv_can_decode} ${_auv_can_traffic}
          ${_auv_protocol_dump} ${CMAKE_CURRENT_BINARY_DIR}/exit_codes)
set_tests_properties(tools_exit_codes PROPERTIES LABELS "unit")

