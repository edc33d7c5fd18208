// CanAdapter: auv-fw's CAN adapter around the vehicle core (vehicle_core.hpp), independent of
// how steps are scheduled.
//
//   poll()  drains the bus: every frame goes through the protocol codec (CRC, rolling counter,
//           ranges; rejections counted by reason), Syncs through the time rules (and, in
//           authenticated mode, their SyncAuth), decoded messages are queued for the next step.
//           In lock-step use poll() stops right after a Sync frame and reports its bus time.
//   step(now)  turns the queued messages into CoreInputs (sample times unwrapped on the
//           firmware's clock, clipped signals marked, heartbeats by node), runs
//           VehicleCore::step() once, and encodes its CoreOutputs: the CommandReplies, the
//           thruster setpoints, then the telemetry. Every frame goes out through one
//           proto::TxCounters (a refused encoding leaves no counter gap).
//
// The schedulers (lock-step: one step per Sync, at the Sync's bus time, lockstep.hpp; real time:
// one step per period at absolute deadlines, realtime.hpp) call exactly these two functions.
//
// Time base (time_base.hpp): the step's `now` is the firmware's time, the bus's time (lock-step:
// the Sync's sim_time; real time: CLOCK_MONOTONIC). The firmware is the bus's time master and
// sends TimeSync every time.sync_period_ms. A sensor's sample time is its frame's sample_time
// (low 14 bits of firmware time in ms, unwrapped against `now`) or, for a sensor configured
// stamp = "receive", the frame's reception time minus its latency (lock-step: the step's time).
//
// Real-time safety: after construction poll() and step() do not allocate, throw, block or do I/O
// other than the non-blocking CanBus calls. All capacities are fixed (kMaxQueuedMessages).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>

#include "auv/firmware/can/time_base.hpp"
#include "auv/firmware/core/command_queue.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/firmware/core/vehicle_core.hpp"
#include "auv/hal/can_bus.hpp"
#include "auv/hal/nonblocking.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"

namespace auv::firmware {

/// Decoded sensor and heartbeat messages held between poll() and step(); more in one period are
/// dropped and counted (the core's capacity, kMaxCoreSamples).
inline constexpr std::size_t kMaxQueuedMessages = kMaxCoreSamples;
/// Frames read by one poll() at most, so a flood cannot starve the step (the rest stay queued
/// in the bus and are read next period).
inline constexpr std::size_t kMaxFramesPerPoll = 256;
/// Largest rolling-counter step accepted on a link (gaps up to 7 lost frames are tolerated and
/// counted; a larger jump refuses one frame and restarts the sequence).
inline constexpr std::uint8_t kMaxCounterDelta = 8;

/// Sync time rules (docs/firmware.md, "Lock-step time"): a Sync is accepted when its time is
/// between half a period and kMaxSyncGapPeriods periods after the previous accepted one;
/// kSyncReanchorCount consecutive rejected Syncs that advance by a step each start a new time
/// base (a restarted simulator).
inline constexpr TimeNs kMaxSyncGapPeriods = 10;
inline constexpr std::uint32_t kSyncReanchorCount = 3;

/// Time that cannot be stolen (docs/firmware.md, "Time base"). A lock-step Sync's sim_time is
/// the simulator's step time in whole ms, so consecutive Syncs of one master are exactly one
/// period apart up to the ms truncation (measured: every interval of a run is the period); one
/// further apart is a lost Sync or a jump, one closer a second master. An accepted Sync whose
/// interval differs from the period by more than kSyncIntervalToleranceNs is irregular: its
/// step holds the previous step's force and does not step the controller (CoreInputs::time_hold),
/// counted in sync_irregular. kTimeFaultIrregularCount irregular Syncs within
/// kTimeFaultWindowSteps steps are a time fault. So are two time lines on one bus: a refused Sync
/// one step (kMaxSyncGapPeriods at most) after the line an irregular Sync left, or one step after
/// the previous refused Sync with an accepted one between them (the real master's Syncs keep
/// coming while a forger's are followed, or the other way round); counted in sync_conflicts, and
/// such Syncs never re-anchor. A time fault is the failsafe cause kCauseTime while its evidence is
/// at most kTimeFaultHoldSteps steps old.
inline constexpr TimeNs kSyncIntervalToleranceNs = 1'500'000;
inline constexpr std::uint32_t kTimeFaultIrregularCount = 3;
inline constexpr std::uint64_t kTimeFaultWindowSteps = 20;
inline constexpr std::uint64_t kTimeFaultHoldSteps = 20;

/// One of each node on the bus (docs/firmware.md, "Fault matrix"). Another firmware: frames on
/// this firmware's own IDs (it never receives its own sends: SocketCAN without
/// CAN_RAW_RECV_OWN_MSGS, the virtual bus) that passed the codec, kForeignFirmwareFrames of
/// them with at most kForeignFirmwareWindowSteps steps between consecutive ones: the failsafe
/// cause kCauseBusConflict while the last is at most kTimeFaultHoldSteps steps old. A duplicate
/// sender on any other ID: kDuplicateSenderBreaks counter breaks (repeated or skipped counters)
/// on that ID, each within kDuplicateSenderWindowSteps steps of the previous one (two senders
/// interleave two counter sequences); reported, not a failsafe (the sample rules and the time
/// rules act on what such a sender's frames do).
inline constexpr std::uint32_t kForeignFirmwareFrames = 5;
inline constexpr std::uint64_t kForeignFirmwareWindowSteps = 20;
inline constexpr std::uint32_t kDuplicateSenderBreaks = 6;
inline constexpr std::uint64_t kDuplicateSenderWindowSteps = 60;

/// ThrusterSetpoints frames per step: enough groups for kMaxThrusters.
inline constexpr std::uint8_t kSetpointFrames = static_cast<std::uint8_t>(
    (kMaxThrusters + proto::kThrustersPerSetpointFrame - 1) / proto::kThrustersPerSetpointFrame);

struct PollResult {
  bool sync = false;        ///< a Sync frame was read (lock-step): run step(sync_time_ns)
  TimeNs sync_time_ns = 0;  ///< its bus time
  std::uint32_t sync_step_index = 0;
  std::size_t frames = 0;  ///< frames read by this call
};

/// Scheduling statistics, filled by the scheduler (real-time mode) and sent in telemetry.
struct TimingStats {
  std::uint64_t periods = 0;          ///< steps run
  std::uint64_t overruns = 0;         ///< steps that ended after the next deadline
  std::uint64_t skipped_periods = 0;  ///< deadlines dropped after overruns (never caught up)
  std::int64_t jitter_max_ns = 0;     ///< max |wake-up time - deadline|
  double jitter_mean_ns = 0.0;        ///< mean |wake-up time - deadline|
  std::int64_t compute_max_ns = 0;    ///< max poll()+step() duration
  double compute_mean_ns = 0.0;
  std::int64_t last_compute_ns = 0;
};

/// The adapter's counters (frames, Syncs, sends) and the core's (CoreCounters), together.
struct LoopCounters {
  std::uint64_t steps = 0;
  std::uint64_t frames_read = 0;
  std::uint64_t frames_ignored = 0;     ///< valid protocol frames not addressed to the firmware
  std::uint64_t queue_overflows = 0;    ///< decoded messages dropped (kMaxQueuedMessages)
  std::uint64_t tx_failures = 0;        ///< sends answered kNoSpace or kError
  std::uint64_t encode_clamped = 0;     ///< telemetry values saturated into their signal range
  std::uint64_t sensor_failures = 0;    ///< transitions of a required sensor to unusable
  std::uint64_t non_finite = 0;         ///< steps with a non-finite estimate or output
  std::uint64_t bad_trajectory_id = 0;  ///< start-trajectory for an id other than 0
  std::uint64_t bad_controller_id = 0;  ///< select-controller for an unknown controller
  std::uint64_t failsafe_steps = 0;
  std::uint64_t sync_rejected = 0;    ///< Syncs refused: time not one step after the previous
  std::uint64_t sync_reanchors = 0;   ///< new time bases taken (kSyncReanchorCount rule)
  std::uint64_t sync_irregular = 0;   ///< accepted Syncs off the period: held steps
  std::uint64_t sync_conflicts = 0;   ///< refused Syncs of a second time line
  std::uint64_t sync_unexpected = 0;  ///< Syncs read by a real-time loop (poll(false)): ignored
  std::uint64_t time_faults =
      0;  ///< time-fault detections (LinkFaultKind kTimeLines, kIrregularSyncs)
  std::uint64_t own_id_frames = 0;      ///< frames on the firmware's own IDs (another firmware)
  std::uint64_t foreign_firmware = 0;   ///< another-firmware detections
  std::uint64_t counter_breaks = 0;     ///< repeated or skipped counters, every ID
  std::uint64_t duplicate_senders = 0;  ///< duplicate-sender detections (one per ID and episode)
};

class CanAdapter {
 public:
  /// Start-up: builds the core (vehicle_core.hpp). Precondition: `cfg` came from
  /// parse_config()/load_config(). `bus` must outlive the loop.
  CanAdapter(const FirmwareConfig& cfg, hal::CanBus& bus);

  /// Reads frames until the bus is empty, kMaxFramesPerPoll were read, or (stop_at_sync) a
  /// Sync frame was read.
  PollResult poll(bool stop_at_sync) AUV_NONBLOCKING;
  /// One control step at bus time now_ns (non-decreasing between calls). step_index is echoed
  /// in ControllerStatus (lock-step: the Sync's index, so the simulator can match the answer).
  void step(TimeNs now_ns, std::uint32_t step_index) AUV_NONBLOCKING;

  /// The last act before the program exits (signal, duration, idle timeout, fatal error): sends
  /// disarmed, zero-thrust setpoints and a heartbeat in state kStopping, so the thrusters stop
  /// now rather than after the ESCs' own timeout, and queues a kStop event. Disarms the loop.
  void shutdown(StopReason reason);

  /// Events for the logger thread (the consumer side of the ring; loop_events.hpp).
  LoopEventRing& events() { return core_.events(); }
  /// Events lost to a full ring (the logger fell behind).
  std::uint64_t events_dropped() const { return core_.events_dropped(); }

  /// Start-up: sends one heartbeat in state kBooting, so a lock-step simulator on another
  /// process knows the firmware is listening before it sends the first Sync.
  void announce();

  /// Lock-step over a bus that stamps frames in simulated bus time (the one-process run's
  /// in-process virtual bus, where the simulator sets the bus time to each frame's release):
  /// a receive-stamped sensor then uses the frame's stamp instead of the step's time.
  void set_lockstep_bus_stamps(bool on) { lockstep_bus_stamps_ = on; }

  /// The scheduler's statistics, sent with the next telemetry.
  void set_timing(const TimingStats& timing) { timing_ = timing; }

  /// The vehicle core this adapter drives.
  const VehicleCore& core() const { return core_; }
  const StepReport& last() const { return core_.last(); }
  /// The adapter's and the core's counters (by value: assembled from both).
  LoopCounters counters() const;
  const TimingStats& timing() const { return timing_; }
  const ModeManager& modes() const { return core_.modes(); }
  /// The arm handshake and the optional MACs (command_authority.hpp).
  const CommandAuthority& authority() const { return core_.authority(); }
  const SensorFrontEnd& front_end() const { return core_.front_end(); }
  const TimeBase& time_base() const { return time_base_; }
  /// The Command queue's accounting (collapsed, superseded, dropped commands).
  const CommandQueueCounters& command_queue() const { return commands_.counters(); }
  /// Safe commands (disarm, hold) taken although the Command link's counter rule refused their
  /// frame as a repeat: a forged frame on the Command ID can make the operator's next counter
  /// look repeated, and the safe direction must not depend on it.
  std::uint64_t safe_counter_bypass() const { return link_.safe_counter_bypass; }
  const proto::LinkReceiver& receiver() const { return receiver_; }
  const ThrustAllocator& allocator() const { return core_.allocator(); }
  const ThrusterModel& thruster_model() const { return core_.thruster_model(); }
  /// The controller law in use (changed by select-controller while disarmed).
  control::ControllerKind controller_kind() const { return core_.controller_kind(); }
  /// Frames rejected by the codec plus unknown or unsupported IDs.
  std::uint64_t rx_rejected() const { return receiver_.rejected_total(); }

 private:
  /// A received message as the core's typed input, waiting for its step: the sample with its
  /// time left open (stamped at the step, on the step's time base), and what stamps it.
  struct Queued {
    CoreSample sample{};
    TimeNs rx_time_ns = 0;  ///< kStepTimeNs: received in lock-step, stamped with the step's time
    /// The sensor whose [time] stamp source turns sample_time_ms into the sample's time; none
    /// for inputs stamped by their reception (ESC telemetry) or not stamped (heartbeats).
    std::optional<SensorId> stamp_sensor{};
    std::uint16_t sample_time_ms = 0;  ///< the frame's 14-bit sample time
  };
  static constexpr TimeNs kStepTimeNs = std::numeric_limits<TimeNs>::min();

  /// The adapter's own counters (LoopCounters without the core's).
  struct LinkCounters {
    std::uint64_t frames_read = 0;
    std::uint64_t frames_ignored = 0;
    std::uint64_t queue_overflows = 0;
    std::uint64_t tx_failures = 0;
    std::uint64_t encode_clamped = 0;
    std::uint64_t sync_rejected = 0;
    std::uint64_t sync_reanchors = 0;
    std::uint64_t sync_irregular = 0;
    std::uint64_t sync_conflicts = 0;
    std::uint64_t sync_unexpected = 0;
    std::uint64_t time_faults = 0;
    std::uint64_t own_id_frames = 0;
    std::uint64_t foreign_firmware = 0;
    std::uint64_t counter_breaks = 0;
    std::uint64_t duplicate_senders = 0;
    std::uint64_t safe_counter_bypass = 0;
  };
  /// Counter breaks of one message ID (duplicate-sender rule).
  struct IdBreaks {
    std::uint64_t last_step = 0;
    std::uint32_t streak = 0;
    bool flagged = false;  ///< reported in this episode
  };

  /// One Command into the step's queue (an overflow counts in queue_overflows).
  void queue_command(const proto::Command& cmd);
  /// The Sync time rules; counts what it refuses, marks irregular and conflicting Syncs.
  bool accept_sync(TimeNs t_ns);
  /// The second-time-line rule for a Sync at t_ns that was not accepted (refused by the time
  /// rules, or by its counter); true when it is one (counted, the time fault raised).
  bool second_line(TimeNs t_ns);
  /// A link fault for the event log of the next step (at most kMaxLinkFaults per step).
  void report_link_fault(LinkFaultKind kind, std::uint32_t can_id, std::uint64_t count);
  /// The duplicate-sender rule for one counter break on the ID of messages_[spec_index].
  void note_counter_break(std::size_t spec_index, std::uint32_t can_id);
  /// The another-firmware rule for one valid frame on an own ID.
  void note_own_id_frame(std::uint32_t can_id);
  /// The link check of one frame (codec, counter rules; MAC-proved IDs unsequenced).
  proto::AnyDecoded link_check(const hal::RxFrame& rx);
  /// What a refused frame still tells: a counter-refused safe command is honoured, a counter
  /// break is noted, a counter-refused Sync may be a second time line.
  void on_refused(const proto::CanFrame& frame, const proto::AnyDecoded& d, bool stop_at_sync);
  /// The second-time-line rule for a Sync refused by its counter.
  void check_refused_sync(const proto::CanFrame& frame);
  /// One accepted frame: another firmware's, a Sync (verified in authenticated mode), a command
  /// or a typed input for the step. true when it is the Sync that closes a lock-step batch.
  bool on_decoded(const hal::RxFrame& rx, const proto::AnyDecoded& d, bool stop_at_sync,
                  PollResult& result);
  /// A (verified) Sync: in lock-step the time rules, and the batch's end when it passes them.
  bool on_sync(const proto::Sync& sync, bool stop_at_sync, PollResult& result);
  /// The 1 Hz frames: the firmware's Heartbeat, then LoopTiming (the scheduler's statistics as
  /// last handed over by set_timing()) and ThrusterLag (the lag in use per group).
  void send_heartbeat(const CoreOutputs& out);
  void send_loop_timing();
  void send_thruster_lag();
  /// The sensor of a sample stamped by its own sample time ([time] stamp = "sensor"); none for
  /// a receive-stamped sensor or a sample without a time.
  std::optional<SensorId> sensor_stamp(const Queued& q) const;
  /// The counter verdict of a sensor sample (docs/protocol.md, "Counter"): when its sample time
  /// is refused by the core's time rules at the next step whatever that step's time (between
  /// half a period and kMaxSyncGapPeriods periods after the last step), the link's acceptance
  /// of its rolling counter is withdrawn (LinkReceiver::retract), so that a stray frame that
  /// passed the CRC and the counter window cannot take the counter of the sensor's next frame.
  /// The sample still goes to the core, which counts its refusal. Nothing before the first step,
  /// for receive-stamped sensors, or while a new time base is pending.
  /// True when it withdrew the counter verdict. `check_order` false: the age rule only (a
  /// StrayWithdrawal goes before q, so the order q will be judged against is not known yet).
  bool judge_sample_counter(const proto::CanFrame& frame, const Queued& q, bool check_order);
  /// The withdrawal to queue before `q` when the link accepted q's frame by the stray rule over
  /// a frame that had jumped ahead of it (that frame was a stray) and the stray's DVL, position
  /// or depth sample was queued: StrayWithdrawal with the stray's stamp (VehicleCore). When the
  /// two frames shared a counter either may be the sender's: the withdrawal is `contested`, and
  /// the front end keeps the more consistent sample (SensorFrontEnd::contest_last). None
  /// otherwise.
  std::optional<Queued> stray_withdrawal(const Queued& q) const;
  /// Follows the last sequence-accepted frame of each sensor (stray_withdrawal): whether its
  /// sample was queued, and its stamp.
  void track_sample(const Queued& q, bool retracted, bool queued);
  /// The one dispatch of a received message into the core's typed input (everything but the
  /// sample's time); false when the core has no use for it (Sync and Command are handled before;
  /// another node's heartbeat, messages the firmware does not consume).
  static bool to_input(const proto::AnyMessage& msg, Queued& out);
  /// The queued input with its time: the sensor's stamp on the current time base, or the
  /// reception time on the step's clock. Called at the step, in arrival order.
  CoreSample stamped(const Queued& q, TimeNs now_ns);
  /// The adapter's refusals as RejectCount totals (CoreInputs::link_rejects).
  std::array<std::uint64_t, kRejectCountKinds> link_rejects() const;
  void send(const proto::Encoded& e);
  template <typename M>
  void send_message(const M& msg);
  void send_setpoints(const ThrustVec& thrust_n, bool armed);
  void send_telemetry(TimeNs now_ns, const CoreOutputs& out);
  /// FailsafeStatus: the active and latched causes, one active cause's age (CauseAges).
  void send_failsafe_status(TimeNs now_ns, const CoreOutputs& out);

  FirmwareConfig cfg_;
  hal::CanBus& bus_;
  proto::LinkReceiver receiver_;
  /// The one set of transmit rolling counters: every frame the firmware sends.
  proto::TxCounters tx_;
  TimeBase time_base_;
  CauseAges cause_ages_;
  VehicleCore core_;
  /// Lock-step frames keep the bus's stamps instead of kStepTimeNs (set_lockstep_bus_stamps).
  bool lockstep_bus_stamps_ = false;

  std::array<Queued, kMaxQueuedMessages> queue_{};
  std::size_t queued_ = 0;
  /// The step's Commands, safe commands first (command_queue.hpp).
  CommandQueue commands_;
  // Value-initialized; the Commands inside take their CommandCode member default (kHold), not 0,
  // which clang-tidy 22's check does not see (a false positive):
  CoreInputs inputs_{};  // NOLINT(bugprone-invalid-enum-default-initialization)

  TimeNs last_step_ns_ = 0;  ///< the last step's time (judge_sample_counter)
  /// The frame in hand was accepted by the link's stray rule over a frame that jumped ahead of
  /// it (LinkReceiver::jumps_bypassed): that frame was the stray.
  bool frame_bypassed_ = false;
  /// The frame in hand was accepted by the stray rule over a frame with the same counter (not a
  /// byte-identical repeat): one of the two is a stray, and the link cannot tell which.
  bool frame_contested_ = false;
  /// The last sequence-accepted frame of each sensor, and of the AHRS's AhrsMotion stream at
  /// index kSensorCount (stray_withdrawal).
  struct SampleTrack {
    bool queued = false;
    std::uint16_t sample_time_ms = 0;
  };
  static std::size_t track_index(const Queued& q);
  std::array<SampleTrack, kSensorCount + 1> sample_track_{};
  TimeNs last_heartbeat_sent_ns_ = 0;
  bool heartbeat_sent_ = false;
  std::uint32_t step_index_ = 0;
  TimeNs last_sync_ns_ = 0;
  bool sync_seen_ = false;
  TimeNs sync_candidate_ns_ = 0;
  std::uint32_t sync_candidates_ = 0;
  bool time_base_restart_ = false;
  // Time rules (kSyncIntervalToleranceNs): the line an irregular Sync left, the previous refused
  // Sync (a second line), and the step count when the evidence was last seen.
  TimeNs left_line_ns_ = 0;
  bool left_line_valid_ = false;
  TimeNs other_line_ns_ = 0;
  bool other_line_valid_ = false;
  bool other_line_interleaved_ = false;  ///< an accepted Sync since the previous refused one
  bool sync_hold_ = false;               ///< the next step's Sync was irregular
  std::array<std::uint64_t, kTimeFaultIrregularCount> irregular_steps_{};  ///< ring of step counts
  std::size_t irregular_head_ = 0;
  std::uint64_t irregular_seen_ = 0;
  std::uint64_t time_evidence_step_ = 0;
  bool time_evidence_ = false;
  bool time_lines_reported_ = false;  ///< this episode's kTimeLines event was sent
  // Another firmware and duplicate senders (kForeignFirmwareFrames, kDuplicateSenderBreaks).
  std::uint64_t poll_step_ = 0;  ///< steps run, as seen by poll()
  std::uint32_t own_id_streak_ = 0;
  std::uint64_t own_id_last_step_ = 0;
  std::uint64_t foreign_evidence_step_ = 0;
  bool foreign_evidence_ = false;
  std::array<IdBreaks, proto::kMessages.size()> id_breaks_{};

  LinkCounters link_{};
  TimingStats timing_{};
};
/// Full sample time from its low 14 bits of bus time in ms: the latest instant <= now_ns whose
/// ms count has those low bits. Pure.
TimeNs unwrap_sample_time(std::uint16_t sample_time_ms, TimeNs now_ns);

}  // namespace auv::firmware
