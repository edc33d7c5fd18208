#include "plant4dof.hpp"

#include "auv/control/kinematics.hpp"
#include "auv/control/model.hpp"

namespace auv::test {

using control::Vec4;

void Plant4Dof::derivative(const Vec4& pose, const Vec4& body_vel, const Vec4& force,
                           const Vec4& disturbance, Vec4& d_pose, Vec4& d_body_vel) const {
  d_pose = control::rotation_j(pose(control::kDofYaw)) * body_vel;
  d_body_vel = (control::hydrodynamics_g(params_, body_vel) + force + disturbance)
                   .cwiseQuotient(control::mass_diagonal(params_));
}

void Plant4Dof::step(const Vec4& force, const Vec4& disturbance, double dt_s, int substeps) {
  const double h = dt_s / static_cast<double>(substeps);
  for (int i = 0; i < substeps; ++i) {
    Vec4 k1p, k1v, k2p, k2v, k3p, k3v, k4p, k4v;
    derivative(pose_, body_vel_, force, disturbance, k1p, k1v);
    derivative(pose_ + 0.5 * h * k1p, body_vel_ + 0.5 * h * k1v, force, disturbance, k2p, k2v);
    derivative(pose_ + 0.5 * h * k2p, body_vel_ + 0.5 * h * k2v, force, disturbance, k3p, k3v);
    derivative(pose_ + h * k3p, body_vel_ + h * k3v, force, disturbance, k4p, k4v);
    pose_ += h / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
    body_vel_ += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
}

}  // namespace auv::test
