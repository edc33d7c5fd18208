// The AUV wire protocol, all of it: an umbrella over
//   auv/protocol/spec.hpp      frame layout constants and the table types (hand-written)
//   auv/protocol/messages.hpp  kinds, enums, typed messages, tables, MessageTraits (generated
//                                  from protocol/auv.dbc by protocol/gen/generate_protocol.py)
//   auv/protocol/codec.hpp     lookups, CRC, encode/decode, TxCounters (hand-written)
// Include only the part a file uses where that is enough; docs/protocol.md explains the design.
#pragma once

#include "auv/protocol/codec.hpp"     // IWYU pragma: export
#include "auv/protocol/messages.hpp"  // IWYU pragma: export
#include "auv/protocol/spec.hpp"      // IWYU pragma: export
