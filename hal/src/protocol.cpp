#include "auv/hal/protocol.hpp"

namespace auv::hal::proto {

std::string_view to_string(MessageKind kind) {
  switch (kind) {
    case MessageKind::kSync:
      return "Sync";
    case MessageKind::kTimeSync:
      return "TimeSync";
    case MessageKind::kCommand:
      return "Command";
    case MessageKind::kThrusterSetpoints:
      return "ThrusterSetpoints";
    case MessageKind::kAhrs:
      return "Ahrs";
    case MessageKind::kAhrsMotion:
      return "AhrsMotion";
    case MessageKind::kPressureDepth:
      return "PressureDepth";
    case MessageKind::kDvlVelocity:
      return "DvlVelocity";
    case MessageKind::kPositionFix:
      return "PositionFix";
    case MessageKind::kThrusterTelemetry:
      return "ThrusterTelemetry";
    case MessageKind::kControllerStatus:
      return "ControllerStatus";
    case MessageKind::kControllerSigma:
      return "ControllerSigma";
    case MessageKind::kControllerError:
      return "ControllerError";
    case MessageKind::kControllerFaults:
      return "ControllerFaults";
    case MessageKind::kLoopTiming:
      return "LoopTiming";
    case MessageKind::kHeartbeat:
      return "Heartbeat";
    case MessageKind::kSyncAuth:
      return "SyncAuth";
    case MessageKind::kCommandReply:
      return "CommandReply";
    case MessageKind::kCount:
      break;
  }
  return "invalid";
}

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
    case RejectReason::kCount:
      break;
  }
  return "invalid";
}

std::string_view to_string(CommandOutcome outcome) {
  const auto raw = static_cast<std::int64_t>(outcome);
  for (const ValueName& n : tables::kOutcomeNames) {
    if (n.raw == raw) {
      return n.name;
    }
  }
  return "invalid";
}

}  // namespace auv::hal::proto
