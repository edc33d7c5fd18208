#include "auv/sim/measurement.hpp"

#include "auv/control/kinematics.hpp"

namespace auv::sim {

control::StateEstimate IdealMeasurement::measure(const double /*t_s*/, const PlantState& truth) {
  control::StateEstimate x;
  x.pose = truth.pose;
  x.pose[control::kDofYaw] = control::wrap_pi(truth.pose[control::kDofYaw]);
  x.body_vel = truth.body_vel;
  return x;
}

}  // namespace auv::sim
