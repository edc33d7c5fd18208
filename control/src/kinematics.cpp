#include "auv/control/kinematics.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace auv::control {

Mat4 rotation_j(double psi_rad) {
  const double c = std::cos(psi_rad);
  const double s = std::sin(psi_rad);
  Mat4 j = Mat4::Identity();
  j(0, 0) = c;
  j(0, 1) = -s;
  j(1, 0) = s;
  j(1, 1) = c;
  return j;
}

Mat4 rotation_j_inv(double psi_rad) {
  const double c = std::cos(psi_rad);
  const double s = std::sin(psi_rad);
  Mat4 j = Mat4::Identity();
  j(0, 0) = c;
  j(0, 1) = s;
  j(1, 0) = -s;
  j(1, 1) = c;
  return j;
}

Mat4 rotation_j_dot(double psi_rad, double r_rad_s) {
  const double c = std::cos(psi_rad);
  const double s = std::sin(psi_rad);
  Mat4 jd = Mat4::Zero();
  jd(0, 0) = -s * r_rad_s;
  jd(0, 1) = -c * r_rad_s;
  jd(1, 0) = c * r_rad_s;
  jd(1, 1) = -s * r_rad_s;
  return jd;
}

RotationSet rotation_set(double psi_rad, double r_rad_s) {
  const double c = std::cos(psi_rad);
  const double s = std::sin(psi_rad);
  RotationSet out;
  out.j(0, 0) = c;
  out.j(0, 1) = -s;
  out.j(1, 0) = s;
  out.j(1, 1) = c;
  out.j_inv(0, 0) = c;
  out.j_inv(0, 1) = s;
  out.j_inv(1, 0) = -s;
  out.j_inv(1, 1) = c;
  out.j_dot(0, 0) = -s * r_rad_s;
  out.j_dot(0, 1) = -c * r_rad_s;
  out.j_dot(1, 0) = c * r_rad_s;
  out.j_dot(1, 1) = -s * r_rad_s;
  return out;
}

double wrap_pi(double angle_rad) {
  if (!std::isfinite(angle_rad)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  double r = std::remainder(angle_rad, kTwoPi);  // exact, in [-pi, pi]
  if (r <= -std::numbers::pi) {
    r += kTwoPi;
  }
  return r;
}

}  // namespace auv::control
