#include "auv/control/sliding_errors.hpp"

#include "auv/control/kinematics.hpp"

namespace auv::control {

bool inputs_finite(const ReferenceSample& ref, const StateEstimate& x) {
  return ref.pos.allFinite() && ref.vel.allFinite() && ref.acc.allFinite() && x.pose.allFinite() &&
         x.body_vel.allFinite();
}

TrackingErrors tracking_errors(const ReferenceSample& ref, const StateEstimate& x,
                               const Vec4& gamma) {
  TrackingErrors te;
  const RotationSet rot = rotation_set(x.pose(kDofYaw), x.body_vel(kDofYaw));
  te.j = rot.j;
  te.j_inv = rot.j_inv;
  te.j_dot = rot.j_dot;
  te.e = ref.pos - x.pose;
  te.e(kDofYaw) = wrap_pi(te.e(kDofYaw));
  te.de = ref.vel - te.j * x.body_vel;
  te.sigma = te.de + gamma.cwiseProduct(te.e);
  return te;
}

}  // namespace auv::control
