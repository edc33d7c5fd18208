#include "auv/protocol/codec.hpp"

namespace auv::proto {

std::string_view to_string(RejectReason reason) {
  switch (reason) {
    case RejectReason::kNone:
      return "none";
    case RejectReason::kUnsupportedFrame:
      return "unsupported_frame";
    case RejectReason::kUnknownId:
      return "unknown_id";
    case RejectReason::kWrongLength:
      return "wrong_length";
    case RejectReason::kBadCrc:
      return "bad_crc";
    case RejectReason::kRepeatedCounter:
      return "repeated_counter";
    case RejectReason::kSkippedCounter:
      return "skipped_counter";
    case RejectReason::kOutOfRange:
      return "out_of_range";
    case RejectReason::kReservedBits:
      return "reserved_bits";
    case RejectReason::kCount:
      break;
  }
  return "invalid";
}

}  // namespace auv::proto
