// The AUV wire protocol, all of it: an umbrella over
//   auv/hal/protocol_spec.hpp      frame layout constants and the table types (hand-written)
//   auv/hal/protocol_messages.hpp  kinds, enums, typed messages, tables, MessageTraits (generated
//                                  from docs/auv.dbc by hal/gen/generate_protocol.py)
//   auv/hal/protocol_codec.hpp     lookups, CRC, encode/decode, TxCounters (hand-written)
// Include only the part a file uses where that is enough; docs/protocol.md explains the design.
#pragma once

#include "auv/hal/protocol_codec.hpp"     // IWYU pragma: export
#include "auv/hal/protocol_messages.hpp"  // IWYU pragma: export
#include "auv/hal/protocol_spec.hpp"      // IWYU pragma: export
