# protocol/: the wire protocol, as pure code (no OS, no clock, no heap in the per-frame paths, no
# exceptions). auv.dbc is its single source; gen/generate_protocol.py writes the message tables
# (include/auv/protocol/messages.hpp) from it. The library holds the frame type, the table-driven
# codec with its E2E CRC and counters, the link receiver's per-ID rules, the bus time master's
# TimeSync logic, the command authority's SipHash MAC and nonces, and the candump text format.
# auv_protocol depends on nothing first-party: hal/ (the OS layer) and every program build on it.
add_library(auv_protocol STATIC
  src/codec.cpp
  src/link_receiver.cpp
  src/time_sync.cpp
  src/authority.cpp
  src/candump_format.cpp)
target_include_directories(auv_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(auv_protocol PRIVATE -fno-exceptions)
auv_warnings(auv_protocol)
