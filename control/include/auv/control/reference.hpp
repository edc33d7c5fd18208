// Reference trajectories with analytic first and second derivatives. Pure, time is an argument.
#pragma once

#include <cstdint>

#include "auv/control/types.hpp"

namespace auv::control {

/// Heading policy for trajectories whose heading the paper does not give.
enum class HeadingMode : std::uint8_t {
  kConstant = 0,  ///< psi_d = heading_rad
  kTangent = 1,   ///< psi_d follows the horizontal path tangent (plus heading_rad)
};

/// Spiral of eq 74: x = a sin(w t), y = a cos(w t) - a, z = c t (paper: a = 1, w = 2, c = 1).
/// The paper gives no heading: constant heading 0 by default (a hovering vehicle holds heading
/// while translating; the tangent of this helix would need a permanent 2 rad/s yaw rate).
struct SpiralParams {
  double radius_m = 1.0;
  double omega_rad_s = 2.0;
  double descent_m_s = 1.0;
  HeadingMode heading_mode = HeadingMode::kConstant;
  double heading_rad = 0.0;
};

/// Section 5.4: constant-depth segments joined by a ramp (kinks where the ramp starts and ends,
/// where the second derivative does not exist and is reported as 0) and a sinusoidal yaw
/// reference psi_d = A sin(2 pi f t). x, y held at 0. The paper gives no numbers; the defaults
/// (docs/control.md section 8) model following a pipeline down a seabed slope, z measured from
/// the depth where the leg starts: 0 -> 2 m at 0.1 m/s, yaw +-0.5 rad with a 20 s period.
struct DepthYawParams {
  double depth_start_m = 0.0;
  double depth_end_m = 2.0;
  double ramp_start_s = 10.0;
  double ramp_end_s = 30.0;
  double yaw_amplitude_rad = 0.5;
  double yaw_frequency_hz = 0.05;
};

enum class TrajectoryKind : std::uint8_t { kSpiral = 0, kDepthYaw = 1 };

struct TrajectoryConfig {
  TrajectoryKind kind = TrajectoryKind::kSpiral;
  SpiralParams spiral{};
  DepthYawParams depth_yaw{};
};

/// Evaluates the configured trajectory at t_s. Allocation-free.
ReferenceSample sample_trajectory(const TrajectoryConfig& cfg, double t_s);

}  // namespace auv::control
