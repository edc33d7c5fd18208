#include "auv/firmware/report/loop_events.hpp"

#include <algorithm>
#include <cinttypes>
#include <cstdarg>
#include <cstdio>
#include <utility>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/estimation/sensor_frontend.hpp"
#include "auv/firmware/estimation/thruster_model.hpp"

namespace auv::firmware {

std::string_view to_string(RejectCount c) {
  switch (c) {
    case RejectCount::kUnsupportedFrame:
      return "unsupported_frame";
    case RejectCount::kUnknownId:
      return "unknown_id";
    case RejectCount::kWrongLength:
      return "wrong_length";
    case RejectCount::kBadCrc:
      return "bad_crc";
    case RejectCount::kRepeatedCounter:
      return "repeated_counter";
    case RejectCount::kSkippedCounter:
      return "skipped_counter";
    case RejectCount::kOutOfRange:
      return "out_of_range";
    case RejectCount::kReservedBits:
      return "reserved_bits";
    case RejectCount::kSync:
      return "sync_time";
    case RejectCount::kSampleFuture:
      return "sample_future";
    case RejectCount::kSampleTooOld:
      return "sample_too_old";
    case RejectCount::kSampleOutOfOrder:
      return "sample_out_of_order";
    case RejectCount::kSampleImplausible:
      return "sample_implausible";
    case RejectCount::kThrusterTelemetry:
      return "thruster_telemetry";
    case RejectCount::kQueueOverflow:
      return "queue_overflow";
    case RejectCount::kCommand:
      return "command";
    case RejectCount::kFusionTooOldDvl:
      return "fusion_too_old_dvl";
    case RejectCount::kFusionTooOldPosition:
      return "fusion_too_old_position";
    case RejectCount::kFusionTooOldDepth:
      return "fusion_too_old_depth";
    case RejectCount::kFusionTooOldAhrs:
      return "fusion_too_old_ahrs";
    case RejectCount::kFusionRingFull:
      return "fusion_ring_full";
    case RejectCount::kCount:
      break;
  }
  return "unknown";
}

std::string_view to_string(LinkFaultKind k) {
  switch (k) {
    case LinkFaultKind::kTimeLines:
      return "time_lines";
    case LinkFaultKind::kIrregularSyncs:
      return "irregular_syncs";
    case LinkFaultKind::kForeignFirmware:
      return "foreign_firmware";
    case LinkFaultKind::kDuplicateSender:
      return "duplicate_sender";
  }
  return "unknown";
}

namespace {

std::string_view stop_text(StopReason r) {
  switch (r) {
    case StopReason::kSignal:
      return "signal";
    case StopReason::kDuration:
      return "duration reached";
    case StopReason::kIdle:
      return "no Sync within the idle timeout";
    case StopReason::kFatal:
      return "fatal error";
  }
  return "unknown";
}

/// A string_view's length as printf's "%.*s" precision (names here are a few dozen characters).
int width(std::string_view s) {
  return static_cast<int>(s.size());
}

/// Appends to buf at len (snprintf semantics, never past size).
__attribute__((format(printf, 4, 5))) void append(char* buf, std::size_t size, std::size_t& len,
                                                  const char* fmt, ...) {
  if (len + 1 >= size) {
    return;
  }
  std::va_list args;
  va_start(args, fmt);
  const int n = std::vsnprintf(buf + len, size - len, fmt, args);
  va_end(args);
  if (n > 0) {
    len = std::min(size - 1, len + static_cast<std::size_t>(n));
  }
}

// The mode change's text, with the failsafe's causes and failed sensors.
void append_mode_change(const LoopEvent& e, char* buf, std::size_t size, std::size_t& len) {
  append(buf, size, len, "mode %.*s -> %.*s", width(to_string(e.from)), to_string(e.from).data(),
         width(to_string(e.to)), to_string(e.to).data());
  if (e.to == Mode::kFailsafe) {
    append(buf, size, len, " (causes:");
    for (const auto& [bit, name] : kFailsafeCauseNames) {
      if ((e.causes & bit) != 0) {
        append(buf, size, len, " %.*s", width(name), name.data());
      }
    }
    for (std::size_t i = 0; i < kSensorCount; ++i) {
      if ((e.failed_sensors & (1U << i)) != 0) {
        const std::string_view sensor = to_string(static_cast<SensorId>(i));
        append(buf, size, len, " %.*s", width(sensor), sensor.data());
      }
    }
    if ((e.failed_sensors & kNavFailedBit) != 0) {
      append(buf, size, len, " navigation");
    }
    append(buf, size, len, ")");
  }
}

// A navigation fault: a numeric reset, or an aid marked inconsistent.
void append_nav_fault(const LoopEvent& e, char* buf, std::size_t size, std::size_t& len) {
  if (e.nav_aid == kNavFaultNumeric) {
    append(buf, size, len,
           "navigation: non-finite or non-PSD state/covariance: filter reset (fault until it "
           "re-initialises)");
  } else {
    const std::string_view aid = to_string(static_cast<NavAid>(e.nav_aid));
    append(buf, size, len,
           "navigation: %.*s marked inconsistent by the %s test (drift statistic %.1f): no "
           "longer fused",
           width(aid), aid.data(), e.nav_drift ? "drift" : "step", e.value);
  }
}

// A link fault the CAN adapter detected (time lines, irregular Syncs, bus conflicts).
void append_link_fault(const LoopEvent& e, char* buf, std::size_t size, std::size_t& len) {
  switch (e.link.kind) {
    case LinkFaultKind::kTimeLines:
      append(buf, size, len,
             "time fault: two Sync time lines on the bus (%" PRIu64
             " Syncs of a second line refused): failsafe cause time",
             e.link.count);
      break;
    case LinkFaultKind::kIrregularSyncs:
      append(buf, size, len,
             "time fault: %" PRIu64 " Syncs off the period within %" PRIu64
             " steps (lost or forged): failsafe cause time",
             e.link.count, kTimeFaultWindowSteps);
      break;
    case LinkFaultKind::kForeignFirmware:
      append(buf, size, len,
             "bus conflict: another firmware on the bus (%" PRIu64
             " frames on this firmware's own IDs, last 0x%03" PRIX32
             "): failsafe cause bus_conflict, zero thrust",
             e.link.count, e.link.can_id);
      break;
    case LinkFaultKind::kDuplicateSender:
      append(buf, size, len,
             "bus conflict: two senders on 0x%03" PRIX32 " (%" PRIu64
             " counter breaks in a row): duplicate node",
             e.link.can_id, e.link.count);
      break;
  }
}

}  // namespace

std::size_t format_event(const LoopEvent& e, char* buf, std::size_t size) {
  if (size == 0) {
    return 0;
  }
  buf[0] = '\0';
  std::size_t len = 0;
  append(buf, size, len, "auv-fw: t=%.3f s ", static_cast<double>(e.time_ns) * 1e-9);
  switch (e.kind) {
    case LoopEventKind::kModeChange:
      append_mode_change(e, buf, size, len);
      break;
    case LoopEventKind::kRejectSummary: {
      append(buf, size, len, "refused since the last report:");
      for (std::size_t i = 0; i < kRejectCountKinds; ++i) {
        if (e.counts[i] != 0) {
          const std::string_view what = to_string(static_cast<RejectCount>(i));
          append(buf, size, len, " %.*s %" PRIu32, width(what), what.data(), e.counts[i]);
        }
      }
      break;
    }
    case LoopEventKind::kTimeBaseRestart:
      append(buf, size, len,
             "new time base (consistent Syncs from another clock): samples, heartbeats and "
             "telemetry of the old one forgotten");
      break;
    case LoopEventKind::kTracking:
      append(buf, size, len,
             e.tracking ? "tracking: the trajectory started (ControllerStatus mode tracking)"
                        : "hold: holding the pose (ControllerStatus mode armed_hold)");
      break;
    case LoopEventKind::kStop:
      append(buf, size, len, "stop (%.*s): disarmed zero-thrust setpoints sent",
             width(stop_text(e.stop)), stop_text(e.stop).data());
      break;
    case LoopEventKind::kUncertainty:
      append(buf, size, len,
             "navigation: horizontal position 1-sigma %.3f m above failsafe.uncertainty_bound_m: "
             "policy %.*s",
             e.value, width(to_string(e.policy)), to_string(e.policy).data());
      break;
    case LoopEventKind::kNavFault:
      append_nav_fault(e, buf, size, len);
      break;
    case LoopEventKind::kThrusterLag: {
      constexpr std::array<const char*, 3> kSources{"prior", "telemetry", "acceleration"};
      append(buf, size, len,
             "thruster lag %s: %.1f ms from %s (plausible %.1f-%.1f ms, confidence %.2f, lead "
             "gain %.2f)",
             e.lag_group == 0 ? "heave" : "horizontal", e.lag_tau_ms,
             kSources[std::min<std::size_t>(e.lag_source, 2)], e.lag_lower_ms, e.lag_upper_ms,
             e.lag_confidence, e.lag_lead_gain);
      break;
    }
    case LoopEventKind::kLinkFault:
      append_link_fault(e, buf, size, len);
      break;
    case LoopEventKind::kThrusterFailed:
      append(buf, size, len,
             "thruster %u telemetry failed (refused %d times in a row): ignored, the thrust "
             "modelled from the setpoints",
             static_cast<unsigned>(e.thruster), kLagTelemetryFailCount);
      break;
  }
  return len;
}

std::size_t drain_events(LoopEventRing& ring, std::FILE* out) {
  std::size_t n = 0;
  LoopEvent e;
  std::array<char, 512> line{};
  while (ring.try_pop(e)) {
    format_event(e, line.data(), line.size());
    std::fprintf(out, "%s\n", line.data());
    ++n;
  }
  if (n > 0) {
    std::fflush(out);
  }
  return n;
}

}  // namespace auv::firmware
