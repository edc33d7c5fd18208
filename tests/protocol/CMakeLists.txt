# protocol/ unit tests (codec, link receiver, TimeSync, authority, candump format, golden frames,
# controller ids) and the checks that keep the generated tables, the golden frames and the codec
# equal to protocol/auv.dbc.
auv_add_gtest(NAME test_protocol
  SOURCES codec_test.cpp authority_test.cpp link_receiver_test.cpp time_sync_test.cpp
          candump_format_test.cpp golden_frames_test.cpp controller_ids_test.cpp text_codec_test.cpp
  LIBS auv_protocol auv_hal auv_control)
target_compile_definitions(test_protocol PRIVATE AUV_DOCS_LOGS_DIR="${PROJECT_SOURCE_DIR}/docs/logs")

# Debian's python3 (with python3-canmatrix and python3-can), not a pyenv or venv shim.
find_program(AUV_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT AUV_SYSTEM_PYTHON3)
  find_program(AUV_SYSTEM_PYTHON3 NAMES python3 REQUIRED)
endif()

auv_host_runnable(_auv_protocol_dump auv-protocol-dump)
auv_unit_test_uses(auv-protocol-dump)

# protocol/auv.dbc is the single source of the wire protocol: the checked-in generated header must be
# what protocol/gen/generate_protocol.py makes of it (run it after editing the DBC; docs/protocol.md).
add_test(NAME protocol_generated_is_current
  COMMAND ${AUV_SYSTEM_PYTHON3} ${PROJECT_SOURCE_DIR}/protocol/gen/generate_protocol.py
          ${PROJECT_SOURCE_DIR}/protocol/auv.dbc
          ${PROJECT_SOURCE_DIR}/protocol/include/auv/protocol/messages.hpp --check)
set_tests_properties(protocol_generated_is_current PROPERTIES LABELS "unit")

# The generator refuses a DBC it cannot map (swapped CppField, missing CppType, wrong DataId,
# IDs of one table with different signals, differing enum names), naming the problem.
add_test(NAME protocol_generator_refuses_unmappable_dbc
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_generator_refuses.py
          ${PROJECT_SOURCE_DIR}/protocol/gen/generate_protocol.py ${PROJECT_SOURCE_DIR}/protocol/auv.dbc)
set_tests_properties(protocol_generator_refuses_unmappable_dbc PROPERTIES LABELS "unit")

# The golden frames test_hal compares against are what tests/protocol/make_golden_frames.py computes
# from the DBC alone (canmatrix, python-can): regenerate them after a deliberate wire change.
add_test(NAME protocol_golden_frames_current
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/make_golden_frames.py
          ${PROJECT_SOURCE_DIR}/protocol/auv.dbc ${CMAKE_CURRENT_SOURCE_DIR}/golden_frames.inc --check)
set_tests_properties(protocol_golden_frames_current PROPERTIES LABELS "unit")

# The DBC documents every message, signal and enumerated value, and the running codec's sample
# frames decode through canmatrix to the same values (tests/protocol/check_dbc.py).
add_test(NAME protocol_dbc_matches_codec
  COMMAND ${AUV_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_dbc.py
          ${PROJECT_SOURCE_DIR}/protocol/auv.dbc ${_auv_protocol_dump})
set_tests_properties(protocol_dbc_matches_codec PROPERTIES LABELS "unit")

