// auv-fw configuration: one TOML file, read and checked once at start-up.
//
// Every field is required and checked; unknown fields are refused too (a misspelt key must not be
// silently replaced by a default). The first problem found stops start-up with one message naming
// the field, e.g.  config: thrusters[3].max_thrust_n must be > 0, got -5
// The reference file with every field documented is firmware/config/auv-fw.toml.
//
// Start-up only: parsing allocates and uses toml++ (which may throw internally; nothing escapes).
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "auv/control/controller.hpp"
#include "auv/control/reference.hpp"
#include "auv/firmware/can/time_base.hpp"
#include "auv/firmware/core/allocation.hpp"
#include "auv/firmware/core/command_authority.hpp"
#include "auv/firmware/core/mode_manager.hpp"
#include "auv/firmware/estimation/sensor_frontend.hpp"
#include "auv/firmware/estimation/thruster_model.hpp"

namespace auv::firmware {

struct LoopConfig {
  double period_ms = 50.0;  ///< control period Ts; also the controller's dt_s
};

struct CanConfig {
  std::string interface = "virtual";  ///< "virtual" (in-process bus) or a SocketCAN name (vcan0)
};

struct RealtimeConfig {
  bool lock_memory = true;       ///< mlockall(MCL_CURRENT | MCL_FUTURE) in real-time mode
  int sched_fifo_priority = 80;  ///< 1..99; 0 = keep the default scheduler
  int cpu = -1;                  ///< CPU the loop thread is pinned to; -1 = no affinity
};

struct HeartbeatConfig {
  double period_ms = 100.0;             ///< period of auv-fw's own heartbeat frame
  double topside_timeout_ms = 1000.0;   ///< > 0
  bool require_topside = false;         ///< failsafe when the topside heartbeat is lost
  double simulator_timeout_ms = 500.0;  ///< > 0
  bool require_simulator = true;        ///< failsafe when the simulator heartbeat is lost
};

struct FailsafeConfig {
  FailsafeAction action = FailsafeAction::kHoldDepth;
  double hold_depth_kp_n_per_m = 200.0;    ///< >= 0
  double hold_depth_kd_n_s_per_m = 300.0;  ///< >= 0
  double hold_depth_max_force_n = 200.0;   ///< > 0, |F_w| limit while holding depth
  /// What to do while the filter's 1-sigma horizontal position uncertainty exceeds
  /// uncertainty_bound_m (mode_manager.hpp, UncertaintyPolicy).
  UncertaintyPolicy uncertainty_policy = UncertaintyPolicy::kHold;
  double uncertainty_bound_m = 0.1;  ///< > 0
  /// [0, 60000]: the sigma stays above the bound this long before the policy acts
  double uncertainty_persist_ms = 1000.0;
  double slow_factor = 0.5;  ///< (0, 1]: trajectory time rate under kSlow
  /// (0, 1e4] m: a start-trajectory command is refused (CommandReply refused_too_far) when the
  /// trajectory's first reference, anchored at the estimated position at start, is farther than
  /// this from that estimate (VehicleCore: the trajectory is relative to the pose at start).
  double start_max_distance_m = 1.0;
};

struct FirmwareConfig {
  LoopConfig loop{};
  CanConfig can{};
  RealtimeConfig realtime{};
  HeartbeatConfig heartbeat{};
  FrontEndConfig sensors{};
  FailsafeConfig failsafe{};
  TimeConfig time{};  ///< TimeSync master and per-sensor time stamping ([time])
  control::ControllerConfig controller{};  ///< dt_s is set from loop.period_ms
  control::TrajectoryConfig trajectory{};
  AllocationConfig allocation{};
  ThrusterModelConfig thruster_model{};  ///< [allocation] thruster_time_constant_s, telemetry
  std::array<std::string, kMaxThrusters> thruster_names{};
  AuthorityConfig
      authority{};  ///< [authority]: arm handshake, optional MACs (command_authority.hpp)
};

/// Parses and checks TOML text. On failure returns false and sets `error` to one line naming
/// the field; `out` is then unspecified.
bool parse_config(std::string_view toml_text, FirmwareConfig& out, std::string& error);
/// Reads `path` and calls parse_config(); a missing or unreadable file is an error too.
bool load_config(const std::string& path, FirmwareConfig& out, std::string& error);

}  // namespace auv::firmware
