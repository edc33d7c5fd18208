// A small 4-DOF plant for control tests and benchmarks (not the simulator): paper eqs 3-10,
// M dxi2 = G(xi2) + F + rho, dxi1 = J(psi) xi2, integrated with classic RK4 with the force and
// disturbance held constant over each call (zero-order hold, as a sampled controller applies).
#pragma once

#include "auv/control/types.hpp"

namespace auv::test {

class Plant4Dof {
 public:
  explicit Plant4Dof(const control::VehicleParams& params) : params_(params) {}

  /// Advances by dt_s in `substeps` equal RK4 steps with force and disturbance held.
  /// Preconditions: dt_s > 0, substeps >= 1.
  void step(const control::Vec4& force, const control::Vec4& disturbance, double dt_s,
            int substeps = 4);

  /// d[xi1; xi2]/dt for a given state (for tests that need the exact derivative).
  void derivative(const control::Vec4& pose, const control::Vec4& body_vel,
                  const control::Vec4& force, const control::Vec4& disturbance,
                  control::Vec4& d_pose, control::Vec4& d_body_vel) const;

  control::StateEstimate state() const { return {pose_, body_vel_}; }
  void set_state(const control::Vec4& pose, const control::Vec4& body_vel) {
    pose_ = pose;
    body_vel_ = body_vel;
  }
  const control::VehicleParams& params() const { return params_; }

 private:
  control::VehicleParams params_;
  control::Vec4 pose_ = control::Vec4::Zero();
  control::Vec4 body_vel_ = control::Vec4::Zero();
};

}  // namespace auv::test
