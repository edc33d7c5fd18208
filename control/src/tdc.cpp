#include "auv/control/tdc.hpp"

namespace auv::control {

TdcController::TdcController(const ControllerConfig& cfg)
    : gains_(cfg.tdc),
      mbar_(cfg.mbar),
      force_limit_(cfg.force_limit),
      tde_(cfg.mbar, tde_delay_periods(cfg), cfg.dt_s) {}

ControlOutput TdcController::update(const ReferenceSample& ref, const StateEstimate& x) {
  ControlOutput out;
  if (!inputs_finite(ref, x)) {
    tde_.push_gap();
    ++stats_.nonfinite_input;
    last_step_valid_ = false;
    out.valid = false;
    return out;
  }
  has_step_ = true;
  if (x.has_body_acc && x.body_acc.allFinite()) {
    tde_.push(x.body_vel, x.body_acc);
  } else {
    tde_.push(x.body_vel);
  }
  const Vec4 h_hat = tde_.estimate();
  const TrackingErrors te = tracking_errors(ref, x, Vec4::Zero());
  const Vec4 a = ref.acc + gains_.kd.cwiseProduct(te.de) + gains_.kp.cwiseProduct(te.e) -
                 te.j_dot * x.body_vel;
  const Vec4 requested = mbar_.cwiseProduct(te.j_inv * a) + h_hat;
  if (!requested.allFinite()) {
    ++stats_.nonfinite_output;
    last_step_valid_ = false;
    out.valid = false;
    return out;  // the history keeps a zero force for this period (nothing was applied)
  }
  out.error = te.e;
  out.force = limit_force(requested, force_limit_, out.saturated_mask);
  if (out.saturated_mask != 0) {
    ++stats_.saturated_steps;
  }
  out.tde_estimate = h_hat;
  tde_.set_last_force(out.force);
  last_step_valid_ = true;
  return out;
}

bool TdcController::report_applied(const Vec4& applied_force) {
  if (!applied_force_usable(has_step_, last_step_valid_, applied_force, stats_)) {
    return false;
  }
  tde_.set_last_force(applied_force);
  return true;
}

void TdcController::reset() {
  tde_.reset();
  has_step_ = false;
  last_step_valid_ = false;
}

}  // namespace auv::control
