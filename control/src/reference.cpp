#include "auv/control/reference.hpp"

#include <cmath>
#include <limits>
#include <numbers>

#include "auv/control/kinematics.hpp"

namespace auv::control {
namespace {

/// Heading along the horizontal tangent, with its first two derivatives, from the first three
/// derivatives of x and y. Where the horizontal speed is zero the tangent is undefined: the
/// offset alone is returned with zero rates.
void tangent_heading(double dx, double dy, double ddx, double ddy, double dddx, double dddy,
                     double offset_rad, double& psi, double& dpsi, double& ddpsi) {
  const double d = dx * dx + dy * dy;
  if (!(d > 0.0)) {
    psi = wrap_pi(offset_rad);
    dpsi = 0.0;
    ddpsi = 0.0;
    return;
  }
  const double n = dx * ddy - dy * ddx;
  const double dn = dx * dddy - dy * dddx;
  const double dd = 2.0 * (dx * ddx + dy * ddy);
  psi = wrap_pi(std::atan2(dy, dx) + offset_rad);
  dpsi = n / d;
  ddpsi = (dn * d - n * dd) / (d * d);
}

ReferenceSample spiral(const SpiralParams& p, double t_s) {
  const double a = p.radius_m;
  const double w = p.omega_rad_s;
  const double s = std::sin(w * t_s);
  const double c = std::cos(w * t_s);
  ReferenceSample ref;
  ref.pos << a * s, a * c - a, p.descent_m_s * t_s, 0.0;
  ref.vel << a * w * c, -a * w * s, p.descent_m_s, 0.0;
  ref.acc << -a * w * w * s, -a * w * w * c, 0.0, 0.0;
  if (p.heading_mode == HeadingMode::kTangent) {
    const double dddx = -a * w * w * w * c;
    const double dddy = a * w * w * w * s;
    tangent_heading(ref.vel(kDofX), ref.vel(kDofY), ref.acc(kDofX), ref.acc(kDofY), dddx, dddy,
                    p.heading_rad, ref.pos(kDofYaw), ref.vel(kDofYaw), ref.acc(kDofYaw));
  } else {
    ref.pos(kDofYaw) = wrap_pi(p.heading_rad);
  }
  return ref;
}

ReferenceSample depth_yaw(const DepthYawParams& p, double t_s) {
  ReferenceSample ref;
  const double span_s = p.ramp_end_s - p.ramp_start_s;
  if (t_s < p.ramp_start_s || !(span_s > 0.0)) {
    ref.pos(kDofZ) = t_s < p.ramp_start_s ? p.depth_start_m : p.depth_end_m;
  } else if (t_s < p.ramp_end_s) {
    const double rate_m_s = (p.depth_end_m - p.depth_start_m) / span_s;
    ref.pos(kDofZ) = p.depth_start_m + rate_m_s * (t_s - p.ramp_start_s);
    ref.vel(kDofZ) = rate_m_s;
  } else {
    ref.pos(kDofZ) = p.depth_end_m;
  }
  const double w = 2.0 * std::numbers::pi * p.yaw_frequency_hz;
  const double s = std::sin(w * t_s);
  ref.pos(kDofYaw) = p.yaw_amplitude_rad * s;
  ref.vel(kDofYaw) = p.yaw_amplitude_rad * w * std::cos(w * t_s);
  ref.acc(kDofYaw) = -p.yaw_amplitude_rad * w * w * s;
  return ref;
}

}  // namespace

ReferenceSample sample_trajectory(const TrajectoryConfig& cfg, double t_s) {
  switch (cfg.kind) {
    case TrajectoryKind::kSpiral:
      return spiral(cfg.spiral, t_s);
    case TrajectoryKind::kDepthYaw:
      return depth_yaw(cfg.depth_yaw, t_s);
  }
  // Not a TrajectoryKind: a non-finite sample, which every controller refuses (valid == false).
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  ReferenceSample bad;
  bad.pos.setConstant(kNan);
  bad.vel.setConstant(kNan);
  bad.acc.setConstant(kNan);
  return bad;
}

}  // namespace auv::control
