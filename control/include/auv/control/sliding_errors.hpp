// Tracking errors and sliding variable of eq 29, shared by every law. Pure functions.
#pragma once

#include "auv/control/types.hpp"

namespace auv::control {

/// Everything a law needs from (reference, state) for one step.
struct TrackingErrors {
  Vec4 e = Vec4::Zero();      ///< zeta1_d - zeta1, yaw wrapped to (-pi, pi]
  Vec4 de = Vec4::Zero();     ///< dzeta1_d - J(psi) xi2 (inertial velocity error)
  Vec4 sigma = Vec4::Zero();  ///< de + Gamma e
  Mat4 j = Mat4::Identity();
  Mat4 j_inv = Mat4::Identity();
  Mat4 j_dot = Mat4::Zero();
};

/// True when every component of the reference and the state is finite.
bool inputs_finite(const ReferenceSample& ref, const StateEstimate& x);

/// Errors for a finite reference and state; gamma is the diagonal of Gamma (1/s).
TrackingErrors tracking_errors(const ReferenceSample& ref, const StateEstimate& x,
                               const Vec4& gamma);

}  // namespace auv::control
