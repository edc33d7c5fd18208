// Vehicle modes and arming. Pure state machine: inputs are commands and the verdicts of the
// step (sensor health, heartbeat ages, finiteness); the output is the mode for this step.
//
//   disarmed --arm (healthy, heartbeats alive)--> armed --disarm--> disarmed
//   armed --any failsafe trigger--> failsafe --disarm--> disarmed
//
// Failsafe is latched: once entered it stays until a disarm command, even if the trigger clears,
// so a flapping sensor cannot re-enable tracking by itself. Re-arming needs a fresh arm command.
// Triggers (each counted and remembered in the latched cause mask):
//   - a required heartbeat (topside, simulator) older than its timeout,
//   - a required sensor stale, missing or invalid (SensorFrontEnd::health()),
//   - a non-finite state estimate or controller / allocation output,
//   - the navigation uncertainty above its bound when the policy is "surface",
//   - a time fault: two Sync time lines on the bus or repeated irregular Sync intervals
//     (CanAdapter's time rules),
//   - another firmware on the bus (frames on the firmware's own IDs that it did not send).
// The failsafe action is configured (FailsafeAction) and carried out by the firmware loop.
// Real-time safety: allocation-free, exception-free, O(1).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>
#include <utility>

#include "auv/control/controller.hpp"
#include "auv/protocol/messages.hpp"

namespace auv::firmware {

enum class Mode : std::uint8_t { kDisarmed = 0, kArmed = 1, kFailsafe = 2 };
std::string_view to_string(Mode mode);

enum class FailsafeAction : std::uint8_t {
  kZeroThrust = 0,  ///< every thruster at zero
  kHoldDepth = 1,   ///< heave only: hold the depth measured at failsafe entry (needs depth)
};
std::string_view to_string(FailsafeAction action);
bool parse_failsafe_action(std::string_view name, FailsafeAction& out);

/// What the vehicle does while the navigation filter's 1-sigma horizontal position uncertainty
/// is above [failsafe] uncertainty_bound_m (dead reckoning without a fix, a DVL dropout).
/// Every crossing of the bound is counted and logged whatever the policy.
enum class UncertaintyPolicy : std::uint8_t {
  kNone = 0,     ///< report only
  kHold = 1,     ///< stop following the trajectory, hold the pose of that instant (armed hold)
  kSlow = 2,     ///< the trajectory's time runs at slow_factor while above the bound
  kSurface = 3,  ///< failsafe (cause nav_uncertainty): heave-only ascent to depth 0
};
std::string_view to_string(UncertaintyPolicy policy);
bool parse_uncertainty_policy(std::string_view name, UncertaintyPolicy& out);

/// Causes, as bits of FailsafeCause masks: the bits of the DBC's FailsafeCause (the VAL_ names
/// of FailsafeStatus.age_cause; FailsafeStatus carries every one, ControllerFaults and
/// CommandReply the first four).
namespace wire = auv::proto;
enum FailsafeCause : std::uint8_t {
  kCauseTopsideHeartbeat = wire::bit(wire::FailsafeCause::kTopsideHeartbeat),
  kCauseSimulatorHeartbeat = wire::bit(wire::FailsafeCause::kSimulatorHeartbeat),
  kCauseSensor = wire::bit(wire::FailsafeCause::kSensor),
  kCauseNonFinite = wire::bit(wire::FailsafeCause::kNonFinite),
  /// Navigation uncertainty above the bound with UncertaintyPolicy::kSurface.
  kCauseNavUncertainty = wire::bit(wire::FailsafeCause::kNavUncertainty),
  /// Two Sync time lines on one bus, or irregular Sync intervals (docs/firmware.md, "Time
  /// base").
  kCauseTime = wire::bit(wire::FailsafeCause::kTime),
  /// Another firmware shares the bus (frames on this firmware's own IDs). The failsafe action is
  /// zero thrust whatever failsafe.action says: the ESCs would see two firmwares' setpoints.
  kCauseBusConflict = wire::bit(wire::FailsafeCause::kBusConflict),
};

/// The causes as the 4-bit fields ControllerFaults failsafe_reason and CommandReply causes carry
/// them: the first four causes, each its own bit; the others are only in FailsafeStatus. Pure.
std::uint8_t wire_causes(std::uint8_t causes);

/// Every cause bit with its name (the DBC's), in bit order: the one table the log lines, the
/// summaries and the sweep tables print causes from.
inline constexpr std::array<std::pair<FailsafeCause, std::string_view>, 7> kFailsafeCauseNames{{
    {kCauseTopsideHeartbeat, to_string(wire::FailsafeCause::kTopsideHeartbeat)},
    {kCauseSimulatorHeartbeat, to_string(wire::FailsafeCause::kSimulatorHeartbeat)},
    {kCauseSensor, to_string(wire::FailsafeCause::kSensor)},
    {kCauseNonFinite, to_string(wire::FailsafeCause::kNonFinite)},
    {kCauseNavUncertainty, to_string(wire::FailsafeCause::kNavUncertainty)},
    {kCauseTime, to_string(wire::FailsafeCause::kTime)},
    {kCauseBusConflict, to_string(wire::FailsafeCause::kBusConflict)},
}};

/// How long each active cause has been active without a break, and whose age FailsafeStatus
/// carries next (one per frame, in turn over the active causes). Feed it the active mask once a
/// step. Real-time safe: fixed arrays, O(causes).
class CauseAges {
 public:
  /// `active`: this step's active causes (ModeManager::active_causes()); `now_ns`: step time.
  /// A cause that was not active at the previous update starts its age at now_ns.
  void update(std::uint8_t active, std::int64_t now_ns);
  /// Age of an active cause at now_ns (0 when inactive; never negative).
  std::int64_t age_ns(wire::FailsafeCause cause, std::int64_t now_ns) const;
  /// The next active cause after the one returned last, in value order, cyclic; kNone when no
  /// cause is active.
  wire::FailsafeCause next();

 private:
  static constexpr std::size_t kCauses = kFailsafeCauseNames.size();
  std::uint8_t active_ = 0;
  std::array<std::int64_t, kCauses> since_ns_{};
  std::size_t last_ = kCauses - 1;
};

/// Commands as received over CAN (decoded by the firmware loop).
enum class CommandKind : std::uint8_t {
  kArm = 0,
  kDisarm = 1,
  kSelectController = 2,  ///< only accepted while disarmed
  kStartTrajectory = 3,   ///< restarts the reference clock at the current step; armed only
  kHold = 4,              ///< stop following the trajectory, hold the current pose; armed only
};

struct Command {
  CommandKind kind = CommandKind::kDisarm;
  control::ControllerKind controller = control::ControllerKind::kGstaTde;  ///< kSelectController
};

/// Why a command was refused (counted by ModeManager).
enum class CommandResult : std::uint8_t {
  kAccepted = 0,
  kRejectedUnhealthy,  ///< arm while a trigger is active
  kRejectedWrongMode,  ///< e.g. select-controller while armed, start-trajectory while disarmed
  kRejectedFailsafe,   ///< arm while failsafe is latched (disarm first)
};

/// The verdicts of one step, evaluated by the firmware loop.
struct StepVerdict {
  bool topside_heartbeat_ok = true;
  bool simulator_heartbeat_ok = true;
  bool sensors_ok = true;
  bool finite_ok = true;
  bool nav_uncertainty_ok = true;  ///< false: above the bound with UncertaintyPolicy::kSurface
  bool time_ok = true;             ///< false: a time fault (kCauseTime)
  bool bus_ok = true;              ///< false: another firmware on the bus (kCauseBusConflict)
};

struct ModeCounters {
  std::uint32_t failsafe_entries = 0;
  std::uint32_t topside_heartbeat_losses = 0;
  std::uint32_t simulator_heartbeat_losses = 0;
  std::uint32_t sensor_failures = 0;
  std::uint32_t non_finite = 0;
  std::uint32_t nav_uncertainty = 0;
  std::uint32_t time_faults = 0;
  std::uint32_t bus_conflicts = 0;
  std::uint32_t commands_accepted = 0;
  std::uint32_t commands_rejected = 0;
};

class ModeManager {
 public:
  /// Applies one command. Arming requires the last evaluated verdict to be clean.
  CommandResult command(const Command& cmd);
  /// The arm preconditions without arming (an arm request, answered by a challenge when
  /// accepted); a refusal is counted like a refused command, an acceptance is not (the confirm
  /// that arms is).
  CommandResult request_arm();
  /// Evaluates the triggers of this step; returns the resulting mode. Counts trigger events once
  /// per entry into failsafe (per cause) while armed.
  Mode update(const StepVerdict& verdict);
  /// The step's own output (the controller's force) was not finite after update() and the
  /// commands: the causes of this step gain kCauseNonFinite, which latches the failsafe when
  /// armed (counted as update() counts a trigger). Returns the resulting mode.
  Mode output_fault();

  Mode mode() const { return mode_; }
  /// Causes that latched the current failsafe (0 outside failsafe).
  std::uint8_t failsafe_causes() const { return causes_; }
  /// Causes active in the last update(), whatever the mode.
  std::uint8_t active_causes() const { return active_; }
  /// Set when a start-trajectory command was accepted; cleared by take_trajectory_start().
  bool take_trajectory_start();
  /// Set when a select-controller command was accepted; cleared by take_controller_select().
  bool take_controller_select(control::ControllerKind& out);
  const ModeCounters& counters() const { return counters_; }

 private:
  Mode mode_ = Mode::kDisarmed;
  std::uint8_t causes_ = 0;
  std::uint8_t active_ = 0;
  bool verdict_seen_ = false;
  bool trajectory_start_ = false;
  bool controller_select_ = false;
  control::ControllerKind selected_ = control::ControllerKind::kGstaTde;
  ModeCounters counters_{};

  /// The transition rule shared by update() and output_fault(): `active` are this step's causes.
  Mode latch(std::uint8_t active);
};

}  // namespace auv::firmware
