// 4-DOF kinematics of eqs 7-13: J(psi), its inverse, dJ/dt, and yaw wrapping. Pure functions.
#pragma once

#include "auv/control/types.hpp"

namespace auv::control {

/// J(psi) of eq 13: maps body velocity xi2 to inertial velocity d(xi1)/dt.
Mat4 rotation_j(double psi_rad);
/// J(psi)^-1 = J(psi)^T (rotation block is orthonormal).
Mat4 rotation_j_inv(double psi_rad);
/// dJ/dt = r * dJ/dpsi.
Mat4 rotation_j_dot(double psi_rad, double r_rad_s);
/// Wraps an angle to (-pi, pi]. Non-finite input gives NaN.
double wrap_pi(double angle_rad);

/// J, J^-1 and dJ/dt from one sine/cosine evaluation (what every law needs each step).
struct RotationSet {
  Mat4 j = Mat4::Identity();
  Mat4 j_inv = Mat4::Identity();
  Mat4 j_dot = Mat4::Zero();
};
RotationSet rotation_set(double psi_rad, double r_rad_s);

}  // namespace auv::control
