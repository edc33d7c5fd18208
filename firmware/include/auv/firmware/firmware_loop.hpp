// FirmwareLoop: one control step of auv-fw, independent of how steps are scheduled.
//
//   poll()  drains the bus: every frame goes through the protocol codec (CRC, rolling counter,
//           ranges; rejections counted by reason), decoded messages are queued for the next step.
//           In lock-step use poll() stops right after a Sync frame and reports its bus time.
//   step(now)  applies the queued messages (sensor samples to the front-end, heartbeats,
//           commands), evaluates freshness and heartbeats, updates the mode, runs the controller
//           and the thrust allocation, sends the thruster setpoints, then the telemetry.
//
// The two schedulers (lock-step: one step per Sync, at the Sync's bus time; real time: one step
// per period at absolute deadlines) call exactly these two functions; see realtime.hpp.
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

#include "auv/control/tracking_controller.hpp"
#include "auv/firmware/allocation.hpp"
#include "auv/firmware/command_authority.hpp"
#include "auv/firmware/config.hpp"
#include "auv/firmware/loop_events.hpp"
#include "auv/firmware/mode_manager.hpp"
#include "auv/firmware/sensor_frontend.hpp"
#include "auv/firmware/thruster_model.hpp"
#include "auv/firmware/time_base.hpp"
#include "auv/hal/can_bus.hpp"
#include "auv/hal/link_receiver.hpp"
#include "auv/hal/nonblocking.hpp"
#include "auv/hal/protocol.hpp"

namespace auv::firmware {

/// Decoded sensor and heartbeat messages held between poll() and step(); more in one period are
/// dropped and counted (a 50 ms period carries about 16; 128 covers a 0.4 s stall).
inline constexpr std::size_t kMaxQueuedMessages = 128;
/// Commands held between poll() and step(), in slots of their own.
inline constexpr std::size_t kMaxQueuedCommands = 16;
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

/// ThrusterSetpoints frames per step: enough groups for kMaxThrusters.
inline constexpr std::uint8_t kSetpointFrames =
    static_cast<std::uint8_t>((kMaxThrusters + hal::proto::kThrustersPerSetpointFrame - 1) /
                              hal::proto::kThrustersPerSetpointFrame);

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
  std::uint64_t sync_rejected = 0;   ///< Syncs refused: time not one step after the previous
  std::uint64_t sync_reanchors = 0;  ///< new time bases taken (kSyncReanchorCount rule)
};

/// What the loop did in its latest step (for tests, logs and the one-process runner).
/// Estimated state in the order [x, y, z, psi, u, v, w, r] (units of control::StateEstimate).
using NavVector = Eigen::Matrix<double, 8, 1>;
using NavCovariance = Eigen::Matrix<double, 8, 8>;

struct StepReport {
  Mode mode = Mode::kDisarmed;
  bool tracking = false;  ///< armed and following the trajectory (else holding a pose)
  control::StateEstimate estimate{};
  /// Covariance of `estimate` at now, in NavVector order; meaningful only when
  /// estimate_has_covariance (the navigation filter; the hold and model policies have none).
  NavCovariance estimate_covariance = NavCovariance::Zero();
  bool estimate_has_covariance = false;
  control::ReferenceSample reference{};
  control::ControlOutput control{};
  control::Vec4 requested = control::Vec4::Zero();  ///< force handed to the allocation
  AllocationResult allocation{};
  /// Mean generalized force the thrusters deliver over the coming period (ThrusterModel): what
  /// the controller is told was applied.
  control::Vec4 delivered = control::Vec4::Zero();
  Health health{};
  bool setpoints_armed = false;
};

class FirmwareLoop {
 public:
  /// Start-up: copies the configuration, builds the controller and the allocation (which
  /// computes the pseudo-inverse). Precondition: `cfg` came from parse_config()/load_config().
  /// `bus` must outlive the loop.
  FirmwareLoop(const FirmwareConfig& cfg, hal::CanBus& bus);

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
  LoopEventRing& events() { return events_; }
  /// Events lost to a full ring (the logger fell behind).
  std::uint64_t events_dropped() const { return events_.dropped(); }

  /// Start-up: sends one heartbeat in state kBooting, so a lock-step simulator on another
  /// process knows the firmware is listening before it sends the first Sync.
  void announce();

  /// Lock-step over a bus that stamps frames in simulated bus time (the one-process run's
  /// in-process virtual bus, where the simulator sets the bus time to each frame's release):
  /// a receive-stamped sensor then uses the frame's stamp instead of the step's time.
  void set_lockstep_bus_stamps(bool on) { lockstep_bus_stamps_ = on; }

  /// The scheduler's statistics, sent with the next telemetry.
  void set_timing(const TimingStats& timing) { timing_ = timing; }

  const StepReport& last() const { return last_; }
  const LoopCounters& counters() const { return counters_; }
  const TimingStats& timing() const { return timing_; }
  const ModeManager& modes() const { return modes_; }
  /// The arm handshake and the optional MACs (command_authority.hpp).
  const CommandAuthority& authority() const { return authority_; }
  const SensorFrontEnd& front_end() const { return front_end_; }
  const TimeBase& time_base() const { return time_base_; }
  const hal::proto::LinkReceiver& receiver() const { return receiver_; }
  const ThrustAllocator& allocator() const { return allocator_; }
  const ThrusterModel& thruster_model() const { return thruster_model_; }
  /// The controller law in use (changed by select-controller while disarmed).
  control::ControllerKind controller_kind() const { return controller_.kind(); }
  /// Frames rejected by the codec plus unknown or unsupported IDs.
  std::uint64_t rx_rejected() const { return receiver_.rejected_total(); }

 private:
  /// A decoded message and the bus's reception time of its frame (RxFrame::timestamp_ns).
  struct Queued {
    hal::proto::AnyMessage msg{};
    TimeNs rx_time_ns = 0;  ///< kStepTimeNs: received in lock-step, stamped with the step's time
  };
  static constexpr TimeNs kStepTimeNs = std::numeric_limits<TimeNs>::min();

  void apply_message(const Queued& q, TimeNs now_ns);
  /// The Sync time rules; counts what it refuses.
  bool accept_sync(TimeNs t_ns);
  /// A new time base was taken (accept_sync's re-anchor): forget what was stamped in the old.
  void restart_time_base(TimeNs now_ns);
  void handle_command(const hal::proto::Command& cmd, TimeNs now_ns);
  void send(const hal::proto::Encoded& e);
  template <typename M>
  void send_message(const M& msg);
  void send_setpoints(const AllocationResult& alloc, bool armed);
  void send_telemetry(TimeNs now_ns);
  /// Mode-change and rate-limited reject-summary events of this step.
  void report_events(TimeNs now_ns, Mode mode);
  std::array<std::uint64_t, kRejectCountKinds> reject_totals() const;
  void push_event(const LoopEvent& e) { (void)events_.try_push(e); }
  control::Vec4 hold_depth_force() const;

  FirmwareConfig cfg_;
  hal::CanBus& bus_;
  hal::proto::LinkReceiver receiver_;
  SensorFrontEnd front_end_;
  TimeBase time_base_;
  /// Lock-step frames keep the bus's stamps instead of kStepTimeNs (set_lockstep_bus_stamps).
  bool lockstep_bus_stamps_ = false;
  ModeManager modes_;
  CommandAuthority authority_;
  control::TrackingController controller_;
  ThrustAllocator allocator_;
  ThrusterModel thruster_model_;

  std::array<Queued, kMaxQueuedMessages> queue_{};
  std::size_t queued_ = 0;
  std::array<hal::proto::Command, kMaxQueuedCommands> commands_{};
  std::size_t commands_queued_ = 0;
  std::array<std::uint8_t, hal::kMaxStandardId + 1> tx_counter_{};

  TimeNs topside_heartbeat_ns_ = 0;
  TimeNs simulator_heartbeat_ns_ = 0;
  bool topside_seen_ = false;
  bool simulator_seen_ = false;
  TimeNs last_heartbeat_sent_ns_ = 0;
  bool heartbeat_sent_ = false;
  TimeNs start_ns_ = 0;
  bool started_ = false;

  bool tracking_ = false;
  TimeNs trajectory_start_ns_ = 0;
  control::Vec4 hold_pose_ = control::Vec4::Zero();
  double failsafe_depth_m_ = 0.0;
  Mode previous_mode_ = Mode::kDisarmed;
  std::uint8_t previous_failed_mask_ = 0;
  std::uint8_t axis_saturated_mask_ = 0;
  control::ControllerKind pending_controller_ = control::ControllerKind::kGstaTde;
  bool controller_change_ = false;
  std::uint32_t step_index_ = 0;
  TimeNs last_sync_ns_ = 0;
  bool sync_seen_ = false;
  TimeNs sync_candidate_ns_ = 0;
  std::uint32_t sync_candidates_ = 0;
  bool time_base_restart_ = false;

  LoopEventRing events_{};
  std::array<std::uint64_t, kRejectCountKinds> reported_rejects_{};
  TimeNs last_reject_report_ns_ = 0;
  bool reject_reported_ = false;
  TimeNs last_step_ns_ = 0;

  StepReport last_{};
  LoopCounters counters_{};
  TimingStats timing_{};
};

/// Full sample time from its low 14 bits of bus time in ms: the latest instant <= now_ns whose
/// ms count has those low bits. Pure.
TimeNs unwrap_sample_time(std::uint16_t sample_time_ms, TimeNs now_ns);

}  // namespace auv::firmware
