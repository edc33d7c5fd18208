// Loop events: what an operator must see in auv-fw's log (mode changes with their failsafe
// causes, rate-limited summaries of refused input by reason, a new time base, the stop), handed
// from the loop to a logger thread through hal::SpscRing so the loop never formats, allocates or
// writes. The logger formats each event with format_event() (one line, no trailing newline).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string_view>

#include "auv/firmware/can/time_base.hpp"
#include "auv/firmware/core/mode_manager.hpp"
#include "auv/hal/spsc_ring.hpp"

namespace auv::firmware {

enum class LoopEventKind : std::uint8_t {
  kModeChange = 0,       ///< from -> to; causes and failed_sensors when `to` is the failsafe
  kRejectSummary = 1,    ///< refused input since the previous summary, by RejectCount
  kTimeBaseRestart = 2,  ///< a new time base (kSyncReanchorCount consistent Syncs)
  kStop = 3,             ///< the final disarmed, zero-thrust setpoints were sent
  kUncertainty = 4,      ///< horizontal 1-sigma (value, m) crossed the bound: policy acts
  kThrusterLag = 5,      ///< a thruster group's lag source changed (prior, telemetry, acceleration)
  kLinkFault = 6,        ///< a fault of the bus itself (link_fault, link_id, link_count)
  kThrusterFailed = 7,   ///< `thruster`'s telemetry refused persistently: ignored from now on
  /// The navigation filter marked an aid inconsistent (nav_aid, nav_drift: by the drift test,
  /// else the step test; value: its drift statistic) or reset itself on a numeric fault
  /// (nav_aid = kNavFaultNumeric).
  kNavFault = 8,
  kTracking = 9,  ///< armed: tracking started (`tracking` true) or back to holding the pose
};

/// What kLinkFault reports (CanAdapter's time rules and bus checks, can_adapter.hpp).
enum class LinkFaultKind : std::uint8_t {
  kTimeLines = 0,        ///< two Sync time lines on the bus: failsafe cause time
  kIrregularSyncs = 1,   ///< kTimeFaultIrregularCount irregular Sync intervals: cause time
  kForeignFirmware = 2,  ///< frames on the firmware's own IDs: cause bus_conflict
  kDuplicateSender = 3,  ///< interleaved counters on one ID (link_id): reported
};
std::string_view to_string(LinkFaultKind k);

/// One link fault the adapter detected, handed to the core's event log (CoreInputs).
struct LinkFault {
  LinkFaultKind kind = LinkFaultKind::kTimeLines;
  std::uint32_t can_id = 0;  ///< the ID concerned (the Sync's, an own ID, the duplicated one)
  std::uint64_t count = 0;   ///< the evidence: Syncs, frames or counter breaks
};
/// LoopEvent::nav_aid of a numeric fault (the filter's reset), not an aid.
inline constexpr std::uint8_t kNavFaultNumeric = 0xFF;

/// Why the loop stopped (kStop).
enum class StopReason : std::uint8_t { kSignal = 0, kDuration = 1, kIdle = 2, kFatal = 3 };

/// Indices of LoopEvent::counts for kRejectSummary.
enum class RejectCount : std::uint8_t {
  kUnsupportedFrame = 0,
  kUnknownId,
  kWrongLength,
  kBadCrc,
  kRepeatedCounter,
  kSkippedCounter,
  kOutOfRange,
  kReservedBits,       ///< a reserved bit set (proto::RejectReason::kReservedBits)
  kSync,               ///< Syncs refused by the time rules
  kSampleFuture,       ///< sensor samples stamped after now
  kSampleTooOld,       ///< older than their sensor's timeout on arrival
  kSampleOutOfOrder,   ///< older than the latest admitted one
  kSampleImplausible,  ///< outside the envelope or over a rate limit
  kQueueOverflow,      ///< decoded messages dropped (kMaxQueuedMessages)
  kCommand,            ///< commands refused (mode rules, bad trajectory or controller id)
  // The navigation filter: samples older than its fusion horizon on arrival, per sensor (the
  // AHRS's heading, yaw rate and acceleration together), and samples its full rings dropped.
  kFusionTooOldDvl,
  kFusionTooOldPosition,
  kFusionTooOldDepth,
  kFusionTooOldAhrs,
  kFusionRingFull,
  kThrusterTelemetry,  ///< ESC telemetry refused (non-finite, absurd, inconsistent, late)
  kCount,
};
inline constexpr std::size_t kRejectCountKinds = static_cast<std::size_t>(RejectCount::kCount);
std::string_view to_string(RejectCount c);

/// Minimum time between two kRejectSummary events.
inline constexpr TimeNs kRejectSummaryPeriodNs = 1'000'000'000;

struct LoopEvent {
  LoopEventKind kind = LoopEventKind::kModeChange;
  TimeNs time_ns = 0;  ///< step time, relative to the loop's first step
  Mode from = Mode::kDisarmed;
  Mode to = Mode::kDisarmed;
  std::uint8_t causes = 0;          ///< failsafe causes (kCause* bits)
  std::uint8_t failed_sensors = 0;  ///< Health::failed_required_mask
  bool tracking = false;            ///< kTracking: true = tracking started, false = hold
  StopReason stop = StopReason::kSignal;
  UncertaintyPolicy policy = UncertaintyPolicy::kNone;    ///< kUncertainty
  double value = 0.0;                                     ///< kUncertainty: the 1-sigma, m
  std::array<std::uint32_t, kRejectCountKinds> counts{};  ///< kRejectSummary deltas
  // kThrusterLag: the group (LagGroup), its source (0 prior, 1 telemetry, 2 acceleration), the
  // time constant in use with the plausible interval, the confidence and the lead gain.
  std::uint8_t lag_group = 0;
  std::uint8_t lag_source = 0;
  double lag_tau_ms = 0.0;
  double lag_lower_ms = 0.0;
  double lag_upper_ms = 0.0;
  double lag_confidence = 0.0;
  double lag_lead_gain = 0.0;
  LinkFault link{};           ///< kLinkFault
  std::uint8_t thruster = 0;  ///< kThrusterFailed
  std::uint8_t nav_aid = 0;   ///< kNavFault: NavAid, or kNavFaultNumeric
  bool nav_drift = false;     ///< kNavFault: marked by the drift test (else the step test)
};

/// Events waiting for the logger; a full ring drops the newest (counted by the ring).
using LoopEventRing = hal::SpscRing<LoopEvent, 64>;

/// One line for `e` in `buf` (always NUL-terminated, truncated to `size`); returns its length.
/// Allocation-free, but meant for the logger thread, not the loop.
std::size_t format_event(const LoopEvent& e, char* buf, std::size_t size);

/// Consumer side: pops every waiting event and writes one line each to `out`; returns how many.
/// Call from the logger thread only (one consumer).
std::size_t drain_events(LoopEventRing& ring, std::FILE* out);

}  // namespace auv::firmware
