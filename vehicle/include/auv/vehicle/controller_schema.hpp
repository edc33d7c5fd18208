// Config field tables shared by auv-fw's config (firmware/config/*.toml) and scenario files
// (sim_host/scenarios/*.toml): one key name, one unit and one allowed range per quantity in both.
//   controller gains   auv-fw [controller] (+ kind)     scenario [gains]
//   .pid, .tdc         auv-fw [controller.pid/.tdc]     scenario [gains.pid/.tdc]
//   vehicle parameters auv-fw [vehicle]                 scenario [plant] (+ initial state)
//   trajectory         auv-fw [trajectory]              scenario [trajectory]
// Bounds: what the code can represent and a hovering AUV can do, with a wide margin
// (docs/firmware.md, "Configuration bounds"; docs/simulator.md next to each key).
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "auv/config/config_schema.hpp"
#include "auv/control/controller.hpp"
#include "auv/control/reference.hpp"
#include "auv/control/types.hpp"

namespace auv::vehicle {

inline constexpr double kMaxMassKg = 1.0e6;      ///< masses, added masses, inertia (kg, kg m^2)
inline constexpr double kMaxDamping = 1.0e6;     ///< linear and quadratic damping coefficients
inline constexpr double kMaxForceN = 1.0e5;      ///< forces: limits, buoyancy, windup tolerance
inline constexpr double kMaxGain = 1.0e6;        ///< GSTA gains, TDC gains
inline constexpr double kMaxPidGain = 1.0e7;     ///< PID gains (defaults are up to 8.3e3)
inline constexpr double kMaxDepthM = 11000.0;    ///< deepest ocean
inline constexpr double kMaxMissionS = 86400.0;  ///< reference times: one day
inline constexpr double kMaxTdeDelayS = 10.0;    ///< h
inline constexpr double kTwoPi = 6.283185307179586;

/// A span over a Vec4, for a kNumbers accessor.
inline std::span<double> four(control::Vec4& v) {
  return {v.data(), 4};
}

template <class T>
using Fields = std::span<const auv::config::Field<T>>;

/// The gains every controller shares (gamma, k1, k2, mu1, mu2, mbar, delta, tde_delay_s, mhat,
/// force_limit, windup_tolerance_n) and the old key tde_delay_ms, refused with its new name.
/// Every 4-vector takes [x, y, z, yaw] or one number for all four.
Fields<control::ControllerConfig> controller_fields();
/// auv-fw's [controller] kind (a scenario names its controllers in sim.controllers).
Fields<control::ControllerConfig> controller_kind_field();
Fields<control::PidGains> pid_fields();
Fields<control::TdcGains> tdc_fields();
Fields<control::VehicleParams> vehicle_params_fields();
/// [trajectory] kind (required), [trajectory.spiral], [trajectory.depth_yaw].
Fields<control::TrajectoryConfig> trajectory_fields();
Fields<control::SpiralParams> spiral_fields();
Fields<control::DepthYawParams> depth_yaw_fields();

/// Reads the controller table at `path` and its "pid" and "tdc" sub-tables; with_kind adds the
/// kind row (auv-fw).
void read_controller(auv::config::Reader& r, std::string_view path, control::ControllerConfig& c,
                     bool with_kind);
/// "[path]", its rows, "[path.pid]", "[path.tdc]": what read_controller() reads back.
void write_controller(std::string& out, std::string_view path, const control::ControllerConfig& c,
                      bool with_kind);

/// Reads [path] (kind), [path.spiral] and [path.depth_yaw]; ramp_end_s must be > ramp_start_s.
void read_trajectory(auv::config::Reader& r, std::string_view path, control::TrajectoryConfig& c);
void write_trajectory(std::string& out, std::string_view path, const control::TrajectoryConfig& c);

}  // namespace auv::vehicle
