// PID baseline (ArduSub-class position hold / tracking without a model):
//   F = J(psi)^-1 (Kp e + Ki I + Kd de + m_ff ddzeta1_d),
//   I_{k+1} = clamp(I_k + Ts e_k, +-integral_limit)            (m_ff = 0 by default: pure PID)
// on the inertial error e (yaw wrapped), derivative on the measured velocity error de (no
// derivative kick from steps in e), gains in force units, integral frozen per body axis while
// that axis is saturated in the direction the increment would push (conditional integration).
#pragma once

#include "auv/control/controller.hpp"
#include "auv/control/saturation.hpp"
#include "auv/control/sliding_errors.hpp"

namespace auv::control {

class PidController {
 public:
  explicit PidController(const ControllerConfig& cfg);
  ControlOutput update(const ReferenceSample& ref, const StateEstimate& x);
  /// Records the applied force of the last step for anti-windup. Returns false, counting a
  /// rejection, when the force is non-finite or no step has run; false silently after a refused
  /// step.
  bool report_applied(const Vec4& applied_force);
  void reset();

  const Vec4& integral() const { return integral_; }
  const ControllerStats& stats() const { return stats_; }

 private:
  void commit_pending();

  PidGains gains_{};
  Vec4 force_limit_ = Vec4::Zero();
  double dt_s_ = 0.05;
  Vec4 integral_ = Vec4::Zero();
  WindupGuard windup_{};
  Vec4 pending_d_integral_ = Vec4::Zero();
  Mat4 pending_j_ = Mat4::Identity();
  Mat4 pending_j_inv_ = Mat4::Identity();
  bool has_pending_ = false;
  bool has_step_ = false;
  bool last_step_valid_ = false;
  ControllerStats stats_{};
};

}  // namespace auv::control
