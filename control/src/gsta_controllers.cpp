#include "auv/control/gsta_controllers.hpp"

#include "auv/control/model.hpp"

namespace auv::control {

GstaCore::GstaCore(const ControllerConfig& cfg, const Vec4& mass)
    : gamma_(cfg.gamma),
      mass_(mass),
      force_limit_(cfg.force_limit),
      gsta_(cfg.gsta, cfg.dt_s),
      windup_(cfg.windup_tolerance_n) {}

void GstaCore::begin() {
  if (!has_pending_) {
    return;
  }
  has_pending_ = false;
  // F = mass (J^-1 a), a contains -lambda: a lambda step d changes F by -mass (J^-1 d).
  const Vec4 d_force = -mass_.cwiseProduct(pending_j_inv_ * pending_d_lambda_);
  bool blocked = false;
  const Vec4 admitted = windup_.admissible(d_force, blocked);
  if (blocked) {
    gsta_.integrate(-(pending_j_ * admitted.cwiseQuotient(mass_)));
  } else {
    gsta_.integrate(pending_d_lambda_);
  }
}

ControlOutput GstaCore::run(const ReferenceSample& ref, const StateEstimate& x, const Vec4& extra) {
  begin();
  has_step_ = true;
  const TrackingErrors te = tracking_errors(ref, x, gamma_);
  const Vec4 theta = gsta_.theta(te.sigma);
  const Vec4 a = ref.acc + gamma_.cwiseProduct(te.de) - te.j_dot * x.body_vel - theta;
  const Vec4 requested = mass_.cwiseProduct(te.j_inv * a) + extra;
  const Vec4 d_lambda = gsta_.increment(te.sigma);

  ControlOutput out;
  if (!requested.allFinite() || !d_lambda.allFinite()) {
    ++stats_.nonfinite_output;
    out.valid = false;
    last_step_valid_ = false;
    return out;
  }
  out.error = te.e;
  out.sigma = te.sigma;
  out.force = limit_force(requested, force_limit_, out.saturated_mask);
  if (out.saturated_mask != 0) {
    ++stats_.saturated_steps;
  }
  windup_.record(requested, out.force);
  last_step_valid_ = true;
  pending_d_lambda_ = d_lambda;
  pending_j_ = te.j;
  pending_j_inv_ = te.j_inv;
  has_pending_ = true;
  return out;
}

ControlOutput GstaCore::reject_input() {
  ++stats_.nonfinite_input;
  last_step_valid_ = false;
  ControlOutput out;
  out.valid = false;
  return out;
}

bool GstaCore::report_applied(const Vec4& applied_force) {
  if (!applied_force_usable(has_step_, last_step_valid_, applied_force, stats_)) {
    return false;
  }
  windup_.set_applied(applied_force);
  return true;
}

void GstaCore::reset() {
  gsta_.reset();
  windup_.reset();
  has_pending_ = false;
  has_step_ = false;
  last_step_valid_ = false;
}

Vec4 nominal_mass(const ControllerConfig& cfg) {
  if ((cfg.mhat.array() == 0.0).all()) {
    return cfg.mbar;
  }
  return cfg.mhat;
}

FullModelGstaController::FullModelGstaController(const ControllerConfig& cfg)
    : model_(cfg.model), core_(cfg, mass_diagonal(cfg.model)) {}

ControlOutput FullModelGstaController::update(const ReferenceSample& ref, const StateEstimate& x) {
  if (!inputs_finite(ref, x)) {
    return core_.reject_input();
  }
  return core_.run(ref, x, -hydrodynamics_g(model_, x.body_vel));
}

NominalGstaController::NominalGstaController(const ControllerConfig& cfg)
    : core_(cfg, nominal_mass(cfg)) {}

NominalGstaController::NominalGstaController(const ControllerConfig& cfg, const Vec4& mass)
    : core_(cfg, mass) {}

ControlOutput NominalGstaController::update(const ReferenceSample& ref, const StateEstimate& x) {
  if (!inputs_finite(ref, x)) {
    return core_.reject_input();
  }
  return core_.run(ref, x, Vec4::Zero());
}

GstaTdeController::GstaTdeController(const ControllerConfig& cfg)
    : delta_(cfg.delta), core_(cfg, cfg.mbar), tde_(cfg.mbar, tde_delay_periods(cfg), cfg.dt_s) {}

ControlOutput GstaTdeController::update(const ReferenceSample& ref, const StateEstimate& x) {
  if (!inputs_finite(ref, x)) {
    tde_.push_gap();
    return core_.reject_input();
  }
  if (x.has_body_acc && x.body_acc.allFinite()) {
    tde_.push(x.body_vel, x.body_acc);
  } else {
    tde_.push(x.body_vel);
  }
  const Vec4 term = delta_.cwiseProduct(tde_.estimate());
  ControlOutput out = core_.run(ref, x, term);
  tde_.set_last_force(out.force);
  if (out.valid) {
    out.tde_estimate = term;
  }
  return out;
}

void GstaTdeController::report_applied(const Vec4& applied_force) {
  if (core_.report_applied(applied_force)) {
    tde_.set_last_force(applied_force);
  }
}

void GstaTdeController::reset() {
  core_.reset();
  tde_.reset();
}

}  // namespace auv::control
