#include "auv/control/pid.hpp"

#include <algorithm>

namespace auv::control {

PidController::PidController(const ControllerConfig& cfg)
    : gains_(cfg.pid),
      force_limit_(cfg.force_limit),
      dt_s_(cfg.dt_s),
      windup_(cfg.windup_tolerance_n) {}

void PidController::commit_pending() {
  if (!has_pending_) {
    return;
  }
  has_pending_ = false;
  // F = J^-1 (... + Ki I): an integral step d changes F by J^-1 (Ki d).
  const Vec4 d_force = pending_j_inv_ * gains_.ki.cwiseProduct(pending_d_integral_);
  bool blocked = false;
  const Vec4 admitted = windup_.admissible(d_force, blocked);
  Vec4 d_integral = pending_d_integral_;
  if (blocked) {
    const Vec4 u = pending_j_ * admitted;
    for (Eigen::Index i = 0; i < 4; ++i) {
      d_integral(i) = gains_.ki(i) > 0.0 ? u(i) / gains_.ki(i) : 0.0;
    }
  }
  if (!d_integral.allFinite()) {
    return;
  }
  integral_ =
      (integral_ + d_integral).cwiseMax(-gains_.integral_limit).cwiseMin(gains_.integral_limit);
}

ControlOutput PidController::update(const ReferenceSample& ref, const StateEstimate& x) {
  ControlOutput out;
  if (!inputs_finite(ref, x)) {
    ++stats_.nonfinite_input;
    last_step_valid_ = false;
    out.valid = false;
    return out;
  }
  commit_pending();
  has_step_ = true;
  const TrackingErrors te = tracking_errors(ref, x, Vec4::Zero());
  const Vec4 u = gains_.kp.cwiseProduct(te.e) + gains_.ki.cwiseProduct(integral_) +
                 gains_.kd.cwiseProduct(te.de) + gains_.feedforward_mass_kg.cwiseProduct(ref.acc);
  const Vec4 requested = te.j_inv * u;
  if (!requested.allFinite()) {
    ++stats_.nonfinite_output;
    last_step_valid_ = false;
    out.valid = false;
    return out;
  }
  out.error = te.e;
  out.force = limit_force(requested, force_limit_, out.saturated_mask);
  if (out.saturated_mask != 0) {
    ++stats_.saturated_steps;
  }
  windup_.record(requested, out.force);
  last_step_valid_ = true;
  pending_d_integral_ = dt_s_ * te.e;
  pending_j_ = te.j;
  pending_j_inv_ = te.j_inv;
  has_pending_ = true;
  return out;
}

bool PidController::report_applied(const Vec4& applied_force) {
  if (!applied_force_usable(has_step_, last_step_valid_, applied_force, stats_)) {
    return false;
  }
  windup_.set_applied(applied_force);
  return true;
}

void PidController::reset() {
  integral_.setZero();
  windup_.reset();
  has_pending_ = false;
  has_step_ = false;
  last_step_valid_ = false;
}

}  // namespace auv::control
