// VehicleCore: the vehicle's control step without CAN. Inputs and outputs are plain structs
// (typed sensor samples already stamped on the firmware's clock, commands, thruster telemetry,
// heartbeats seen), so the step can be driven and tested without frames or a bus; CanAdapter
// (can_adapter.hpp) is the CAN adapter around it.
//
// step(inputs, now) reads top to bottom, each stage once:
//   1. ingest    a new time base first (CoreInputs::time_base_restart), then every sample in
//                arrival order: sensor samples through SensorFrontEnd's admission rules, ESC
//                telemetry into the ThrusterModel, heartbeats of the simulator and the topside.
//   2. estimate  the state estimate and the sensor health at now (SensorFrontEnd: the navigation
//                filter or the configured policy).
//   3. decide    the mode: ModeManager::update() with the step's verdict (sensors, heartbeat
//                ages, a finite estimate), then the commands in arrival order (CommandAuthority's
//                checks, the arm handshake, ModeManager's rules); a controller selected while
//                disarmed is installed here; then the uncertainty policy (the filter's horizontal
//                1-sigma above [failsafe] uncertainty_bound_m: hold, slow the trajectory, or
//                none; "surface" acts through the verdict as a failsafe cause).
//   4. force     ONE generalized force: armed tracking (the trajectory's reference) or armed
//                holding a pose (both the controller's output); failsafe: the hold-depth action or
//                zero; disarmed: zero. A controller output that is not finite is the one way the
//                mode still changes after stage 3 (ModeManager::output_fault(): failsafe, cause
//                non-finite), and the force is then the failsafe's.
//   5. allocate  that force, once (ThrustAllocator); the per-axis saturation mask of what the
//                allocation could not deliver; the lag lead and the delivered force
//                (ThrusterModel), which the controller and the front-end learn from.
//   6. publish   CoreOutputs: the thruster setpoints and their armed flag, the CommandReplies,
//                the status and telemetry values; mode-change and refused-input events into the
//                event ring (loop_events.hpp).
//
// Time: `now` is the firmware's time (time_base.hpp), non-decreasing between steps except across
// a time_base_restart. Sample times are absolute on the same clock (the adapter unwraps them).
//
// Real-time safety: after construction step() and shutdown() do not allocate, throw, block or do
// I/O; every capacity is fixed (kMaxCoreSamples, kMaxCoreCommands, the reply limit).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <variant>

#include "auv/control/tracking_controller.hpp"
#include "auv/firmware/core/allocation.hpp"
#include "auv/firmware/core/command_authority.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/firmware/core/mode_manager.hpp"
#include "auv/firmware/estimation/sensor_frontend.hpp"
#include "auv/firmware/estimation/thruster_model.hpp"
#include "auv/firmware/report/loop_events.hpp"
#include "auv/hal/nonblocking.hpp"
#include "auv/hal/time.hpp"
#include "auv/protocol/messages.hpp"

namespace auv::firmware {

/// Samples (sensor, telemetry, heartbeat) one step takes at most; the adapter counts what it
/// cannot hand over (a 50 ms period carries about 16; 128 covers a 0.4 s stall).
inline constexpr std::size_t kMaxCoreSamples = 128;
/// Commands one step takes at most, in slots of their own.
inline constexpr std::size_t kMaxCoreCommands = 16;

/// One ESC's thrust report, received at rx_ns on the step's clock (a value after the step's time
/// is taken as the step's time).
struct ThrusterTelemetrySample {
  std::size_t thruster = 0;
  double thrust_n = 0.0;
  bool armed = false;
  TimeNs rx_ns = 0;
};

/// Another node whose heartbeat the firmware watches (HeartbeatConfig).
enum class PeerNode : std::uint8_t { kSimulator = 0, kTopside = 1 };

/// A heartbeat of `node` arrived for this step (its age is counted from the step's time).
struct HeartbeatSeen {
  PeerNode node = PeerNode::kSimulator;
};

/// The link's evidence that the last sample of `sensor` (DVL, position, depth or AhrsMotion) came
/// from a stray frame: the sender's next frame continued the frame before it (docs/protocol.md,
/// "Counter"). Placed just before that next sample; the stray's sample is withdrawn
/// (SensorFrontEnd::withdraw_last) if it was the sensor's last one and taken at time_ns.
/// `motion`: the AHRS's AhrsMotion stream (SensorFrontEnd::withdraw_last_motion). `contested`
/// (DVL, position, depth): the two frames shared a counter, so either may be the stray; the
/// front end keeps the sample more consistent with the sensor's reference
/// (SensorFrontEnd::contest_last).
struct StrayWithdrawal {
  SensorId sensor = SensorId::kDvl;
  TimeNs time_ns = 0;  ///< the stray's sample time
  bool contested = false;
  bool motion = false;
};

/// One input sample, in the order it arrived.
using CoreSample = std::variant<AhrsSample, AhrsMotionSample, DepthSample, DvlSample, PositionFix,
                                ThrusterTelemetrySample, HeartbeatSeen, StrayWithdrawal>;

/// Everything one step takes in. Fixed capacity; push_* refuse (false) when full.
struct CoreInputs {
  std::array<CoreSample, kMaxCoreSamples> samples{};
  std::size_t sample_count = 0;
  /// Commands as decoded (hal/protocol.hpp: plain structs, with their MAC and freshness fields
  /// for CommandAuthority). No `{}`: each element takes its members' defaults; `{}` reads to
  /// clang-tidy as a zero CommandCode (bugprone-invalid-enum-default-initialization).
  std::array<proto::Command, kMaxCoreCommands> commands;
  std::size_t command_count = 0;
  /// A new time base starts with this step (the adapter's Sync re-anchor rule): everything the
  /// core remembers with a time of the old one is forgotten before the samples are taken.
  bool time_base_restart = false;
  /// This step's Sync came off the period (CanAdapter's time rules): armed, the step holds
  /// the previous step's force and does not step the controller (ForceSource::kHeld), so no
  /// tracking step runs on data that only a jump in time made fresh.
  bool time_hold = false;
  /// A time fault is active (failsafe cause kCauseTime).
  bool time_fault = false;
  /// Another firmware is on the bus (failsafe cause kCauseBusConflict: zero thrust).
  bool bus_conflict = false;
  /// Link faults detected since the previous step, for the event log.
  std::array<LinkFault, 4> link_faults{};
  std::size_t link_fault_count = 0;
  /// Refused input the adapter counted, as running totals by RejectCount (frame checks, Syncs,
  /// queue overflow); the core adds its own (samples, commands) to the kRejectSummary event.
  std::array<std::uint64_t, kRejectCountKinds> link_rejects{};

  bool push_sample(const CoreSample& s) {
    if (sample_count == samples.size()) {
      return false;
    }
    samples[sample_count++] = s;
    return true;
  }
  bool push_command(const proto::Command& c) {
    if (command_count == commands.size()) {
      return false;
    }
    commands[command_count++] = c;
    return true;
  }
  /// Empties the samples, commands and link faults (keeps link_rejects, clears the flags).
  void clear() {
    sample_count = 0;
    command_count = 0;
    time_base_restart = false;
    time_hold = false;
    time_fault = false;
    bus_conflict = false;
    link_fault_count = 0;
  }
};

/// Where the step's one force came from (stage 4).
enum class ForceSource : std::uint8_t {
  kTrack = 0,      ///< armed, following the trajectory: the controller's force
  kHoldPose = 1,   ///< armed, holding a pose: the controller's force
  kHoldDepth = 2,  ///< failsafe action hold_depth: heave only
  kZero = 3,       ///< disarmed, failsafe zero_thrust, or a non-finite controller output
  /// Armed, a Sync off the period (CoreInputs::time_hold): the previous step's force again, the
  /// controller not stepped.
  kHeld = 4,
};

/// What one step publishes (stage 6). The adapter encodes these and nothing else of the core.
struct CoreOutputs {
  /// Setpoints, one per configured thruster (size = allocation count); zero unless armed.
  ThrustVec thrust_n;
  bool armed = false;  ///< the setpoints' armed flag
  /// Replies to this step's commands, in order (at most CommandAuthority::kMaxRepliesPerStep).
  std::array<proto::CommandReply, CommandAuthority::kMaxRepliesPerStep> replies;
  std::size_t reply_count = 0;
  // Status and telemetry values.
  Mode mode = Mode::kDisarmed;
  bool tracking = false;  ///< armed and following the trajectory
  control::ControllerKind controller = control::ControllerKind::kGstaTde;
  ForceSource force = ForceSource::kZero;
  std::uint8_t failsafe_causes = 0;  ///< ModeManager::failsafe_causes()
  std::uint8_t active_causes = 0;    ///< ModeManager::active_causes()
  std::uint8_t saturated_mask = 0;   ///< bit i: axis i delivered less than requested (armed only)
  bool healthy = false;              ///< every required sensor usable
  control::Vec4 sigma = control::Vec4::Zero();  ///< the controller's sliding variables
  control::Vec4 error = control::Vec4::Zero();  ///< the controller's tracking errors
  std::uint64_t sensor_failures = 0;            ///< running count (CoreCounters)
  std::uint64_t non_finite = 0;                 ///< running count (CoreCounters)
  TimeNs uptime_ns = 0;  ///< step time since the first step of this time base
};

struct CoreCounters {
  std::uint64_t steps = 0;
  std::uint64_t sensor_failures = 0;    ///< transitions of a required sensor to unusable
  std::uint64_t non_finite = 0;         ///< steps with a non-finite estimate or output
  std::uint64_t bad_trajectory_id = 0;  ///< start-trajectory for an id other than 0
  std::uint64_t start_too_far = 0;      ///< start refused: first reference beyond the limit
  std::uint64_t bad_controller_id = 0;  ///< select-controller for an unknown controller
  std::uint64_t failsafe_steps = 0;
  /// Steps by the navigation filter's health (NavHealth order: missing, ok, degraded, stale,
  /// dead_reckoning, fault); kFilter only.
  std::array<std::uint64_t, kNavHealthCount> nav_health_steps{};
  /// Crossings of [failsafe] uncertainty_bound_m (rising edges), and steps above it.
  std::uint64_t uncertainty_triggers = 0;
  std::uint64_t uncertainty_steps = 0;
  /// Step time (since the first step) of the first crossing; negative: none.
  double uncertainty_first_s = -1.0;
  double position_sigma_max_m = 0.0;  ///< largest horizontal 1-sigma while armed
  std::uint64_t held_steps = 0;       ///< armed steps held for a Sync off the period
};

/// Estimated state in the order [x, y, z, psi, u, v, w, r] (units of control::StateEstimate).
using NavVector = Eigen::Matrix<double, 8, 1>;
using NavCovariance = Eigen::Matrix<double, 8, 8>;

/// What the core did in its latest step (for tests, logs and the one-process runner).
struct StepReport {
  Mode mode = Mode::kDisarmed;
  bool tracking = false;  ///< armed and following the trajectory (else holding a pose)
  control::StateEstimate estimate{};
  /// Covariance of `estimate` at now, in NavVector order; meaningful only when
  /// estimate_has_covariance (the navigation filter; the hold and model policies have none).
  NavCovariance estimate_covariance = NavCovariance::Zero();
  bool estimate_has_covariance = false;
  /// The reference of the latest armed step (kept while not armed).
  control::ReferenceSample reference{};
  control::ControlOutput control{};
  ForceSource force = ForceSource::kZero;
  control::Vec4 requested = control::Vec4::Zero();  ///< force handed to the allocation
  AllocationResult allocation{};
  /// Mean generalized force the thrusters deliver over the coming period (ThrusterModel): what
  /// the controller is told was applied.
  control::Vec4 delivered = control::Vec4::Zero();
  Health health{};
  bool setpoints_armed = false;
};

class VehicleCore {
 public:
  /// Start-up: copies the configuration, builds the controller and the allocation (which
  /// computes the pseudo-inverse). Precondition: `cfg` came from parse_config()/load_config().
  explicit VehicleCore(const FirmwareConfig& cfg);
  VehicleCore(const VehicleCore&) = delete;
  VehicleCore& operator=(const VehicleCore&) = delete;

  /// One control step at firmware time now_ns (stages 1-6 above). The reference stays valid
  /// until the next step() or shutdown().
  const CoreOutputs& step(const CoreInputs& in, TimeNs now_ns) AUV_NONBLOCKING;

  /// The last act before the program exits: disarms and returns disarmed zero setpoints (no
  /// replies), and queues a kStop event at the latest step's time.
  const CoreOutputs& shutdown(StopReason reason) AUV_NONBLOCKING;

  /// Events for the logger thread (the consumer side of the ring; loop_events.hpp).
  LoopEventRing& events() { return events_; }
  std::uint64_t events_dropped() const { return events_.dropped(); }

  const StepReport& last() const { return last_; }
  const CoreOutputs& outputs() const { return out_; }
  const CoreCounters& counters() const { return counters_; }
  const ModeManager& modes() const { return modes_; }
  const CommandAuthority& authority() const { return authority_; }
  /// The adapter's access to the frame-level part of the authority (Sync authentication,
  /// duplicate Command frames), which it applies while reading the bus.
  CommandAuthority& link_authority() { return authority_; }
  const SensorFrontEnd& front_end() const { return front_end_; }
  const ThrustAllocator& allocator() const { return allocator_; }
  const ThrusterModel& thruster_model() const { return thruster_model_; }
  control::ControllerKind controller_kind() const { return controller_.kind(); }
  const FirmwareConfig& config() const { return cfg_; }

 private:
  void restart_time_base(TimeNs now_ns);
  /// The uncertainty policy of this step (after the mode and the commands, before the force).
  void apply_uncertainty_policy(TimeNs now_ns, TimeNs step_ns);
  /// Trajectory time of the step at now_ns (slowed by UncertaintyPolicy::kSlow).
  double trajectory_time_s(TimeNs now_ns) const;
  void ingest(const CoreSample& s, TimeNs now_ns);
  /// Step 2: the estimate, the thruster model's acceleration check, sensor health and its
  /// newly failed sensors (counted).
  void estimate(TimeNs now_ns);
  /// Step 5: the chosen force allocated once (a held step keeps the last allocation), the lag
  /// model's lead and delivered force; true when the setpoints go out armed.
  bool allocate_and_deliver(TimeNs now_ns);
  StepVerdict verdict(TimeNs now_ns, const CoreInputs& in);
  void handle_command(const proto::Command& cmd, TimeNs now_ns);
  /// An admitted wire command as the mode manager's Command; the refusal's outcome (counted)
  /// when an argument is bad or a start is too far from the trajectory's first point.
  std::optional<proto::CommandOutcome> to_core_command(const proto::Command& cmd, Command& c);
  /// What an accepted command changes beyond the mode: the controller reset and hold pose on
  /// arm, the pending controller, the trajectory's anchor and start, the hold pose.
  void on_accepted(const Command& c, Mode before, TimeNs now_ns);
  void reply(const proto::CommandReply& r, TimeNs now_ns);
  /// kNavFault events for the filter's new marks and numeric resets since the previous step.
  void report_nav_faults(TimeNs now_ns);
  /// Stage 4: sets last_.reference (armed), control, requested and force; returns the source.
  /// time_hold: CoreInputs::time_hold.
  ForceSource choose_force(TimeNs now_ns, bool time_hold);
  control::Vec4 hold_depth_force() const;
  void publish(TimeNs now_ns, const CoreInputs& in);
  /// A LoopEvent per thruster-lag source change, at most one per group and second.
  void report_lag_sources(TimeNs now_ns, TimeNs t_ns);
  /// A reject summary when something new was refused, at most one per kRejectSummaryPeriodNs.
  void report_rejects(TimeNs now_ns, TimeNs t_ns, const CoreInputs& in);
  void report_events(TimeNs now_ns, Mode mode, bool tracking, const CoreInputs& in);
  std::array<std::uint64_t, kRejectCountKinds> reject_totals(const CoreInputs& in) const;
  /// The core's own refusal counters as RejectCount totals (some restart with a time base).
  std::array<std::uint64_t, kRejectCountKinds> core_rejects() const;
  /// After a time base's resets: keeps what they took from core_rejects() (`before`) in
  /// carried_rejects_, so reject_totals() never goes down.
  void carry_rejects(const std::array<std::uint64_t, kRejectCountKinds>& before);
  void push_event(const LoopEvent& e) { (void)events_.try_push(e); }

  FirmwareConfig cfg_;
  SensorFrontEnd front_end_;
  ModeManager modes_;
  CommandAuthority authority_;
  control::TrackingController controller_;
  ThrustAllocator allocator_;
  ThrusterModel thruster_model_;

  TimeNs topside_heartbeat_ns_ = 0;
  TimeNs simulator_heartbeat_ns_ = 0;
  bool topside_seen_ = false;
  bool simulator_seen_ = false;
  TimeNs start_ns_ = 0;
  bool started_ = false;
  TimeNs last_step_ns_ = 0;

  bool tracking_ = false;
  TimeNs trajectory_start_ns_ = 0;
  /// Trajectory time lost to UncertaintyPolicy::kSlow since the start (0 when never slowed).
  TimeNs trajectory_lag_ns_ = 0;
  bool uncertainty_above_ = false;
  bool uncertainty_acting_ = false;        ///< above for uncertainty_persist_ms: the policy acts
  TimeNs uncertainty_above_since_ns_ = 0;  ///< when the sigma last rose above the bound
  control::Vec4 hold_pose_ = control::Vec4::Zero();
  /// The estimated position [x y z] at the accepted start: the trajectory is relative to it (its
  /// positions are added to it; yaw stays absolute), as missions are relative to home.
  Eigen::Vector3d trajectory_anchor_m_ = Eigen::Vector3d::Zero();
  double failsafe_depth_m_ = 0.0;
  Mode previous_mode_ = Mode::kDisarmed;
  bool previous_tracking_ = false;  ///< ControllerStatus tracking (armed) at the previous step
  std::uint8_t previous_failed_mask_ = 0;
  /// The filter's fault counters at the previous step (kNavFault events on a change).
  std::uint64_t nav_numeric_resets_seen_ = 0;
  std::array<NavAidState, kNavAidCount> nav_aid_state_seen_{};
  control::ControllerKind pending_controller_ = control::ControllerKind::kGstaTde;
  bool controller_change_ = false;

  LoopEventRing events_{};
  std::array<std::uint64_t, kRejectCountKinds> reported_rejects_{};
  /// Refusals counted in earlier time bases by counters the restart reset (carry_rejects()).
  std::array<std::uint64_t, kRejectCountKinds> carried_rejects_{};
  TimeNs last_reject_report_ns_ = 0;
  bool reject_reported_ = false;
  std::array<std::uint8_t, kLagGroupCount> reported_lag_source_{};  ///< kThrusterLag events
  std::array<TimeNs, kLagGroupCount> lag_event_ns_{};
  std::array<bool, kLagGroupCount> lag_reported_{};
  std::uint8_t reported_failed_thrusters_ = 0;  ///< kThrusterFailed events sent (bit per thruster)

  StepReport last_{};
  // Value-initialized; the Commands inside take their CommandCode member default (kHold), not 0,
  // which clang-tidy 22's check does not see (a false positive):
  CoreOutputs out_{};  // NOLINT(bugprone-invalid-enum-default-initialization)
  CoreCounters counters_{};
};

/// Bit i set when axis i of `achieved` differs from `requested` by more than tolerance_n. Pure.
std::uint8_t axis_saturation_mask(const control::Vec4& requested, const control::Vec4& achieved,
                                  double tolerance_n);

}  // namespace auv::firmware
