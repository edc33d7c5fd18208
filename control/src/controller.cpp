#include "auv/control/controller.hpp"

#include <cmath>

#include "auv/control/tde.hpp"

namespace auv::control {
namespace {

bool all_positive(const Vec4& v) {
  return v.allFinite() && (v.array() > 0.0).all();
}
bool all_non_negative(const Vec4& v) {
  return v.allFinite() && (v.array() >= 0.0).all();
}
bool positive(double x) {
  return std::isfinite(x) && x > 0.0;
}
bool non_negative(double x) {
  return std::isfinite(x) && x >= 0.0;
}

/// Finite and >= 0, or +inf (used for limits where inf means "none").
bool non_negative_or_inf(const Vec4& v) {
  for (Eigen::Index i = 0; i < 4; ++i) {
    if (std::isnan(v(i)) || v(i) < 0.0) {
      return false;
    }
  }
  return true;
}

bool model_masses_ok(const VehicleParams& p) {
  return positive(p.m_u_kg) && positive(p.m_v_kg) && positive(p.m_w_kg) && positive(p.i_r_kgm2);
}

bool model_rest_ok(const VehicleParams& p) {
  return non_negative(p.k_u) && non_negative(p.k_uu) && non_negative(p.k_v) &&
         non_negative(p.k_vv) && non_negative(p.k_w) && non_negative(p.k_ww) &&
         non_negative(p.k_r) && non_negative(p.k_rr) && std::isfinite(p.buoyancy_w_n);
}

bool gsta_gains_ok(const GstaGains& g) {
  if (!all_positive(g.k1) || !all_positive(g.k2)) {
    return false;
  }
  if (!all_non_negative(g.mu1) || !all_non_negative(g.mu2)) {
    return false;
  }
  return ((g.mu1 + g.mu2).array() > 0.0).all();
}

bool pid_gains_ok(const PidGains& g) {
  return all_non_negative(g.kp) && all_non_negative(g.ki) && all_non_negative(g.kd) &&
         all_non_negative(g.feedforward_mass_kg) && non_negative_or_inf(g.integral_limit) &&
         (g.integral_limit.array() > 0.0).all();
}

}  // namespace

std::string_view to_string(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kFullModelGsta:
      return "full_model";
    case ControllerKind::kNominalGsta:
      return "nominal_gsta";
    case ControllerKind::kGstaTde:
      return "gsta_tde";
    case ControllerKind::kPid:
      return "pid";
    case ControllerKind::kGstaKnownInertia:
      return "gsta_known_inertia";
    case ControllerKind::kTdc:
      return "tdc";
  }
  return "unknown";
}

bool parse_controller_kind(std::string_view name, ControllerKind& out) {
  for (const ControllerKind k : kAllControllerKinds) {
    if (name == to_string(k)) {
      out = k;
      return true;
    }
  }
  return false;
}

std::string_view to_string(ConfigError err) {
  switch (err) {
    case ConfigError::kOk:
      return "ok";
    case ConfigError::kBadPeriod:
      return "dt_s must be finite and > 0";
    case ConfigError::kBadDelay:
      return "tde_delay_s must be >= dt_s and at most the TDE history capacity in periods";
    case ConfigError::kBadGain:
      return "a gain is non-finite or out of range";
    case ConfigError::kBadMass:
      return "a mass is non-finite or <= 0 (mhat: all zero or all > 0)";
    case ConfigError::kBadLimit:
      return "a force limit or the windup tolerance is negative or NaN";
    case ConfigError::kBadKind:
      return "unknown controller kind";
    case ConfigError::kBadModel:
      return "a vehicle damping coefficient is negative or a model field is non-finite";
  }
  return "unknown config error";
}

int tde_delay_periods(const ControllerConfig& cfg) {
  return static_cast<int>(std::lround(cfg.tde_delay_s / cfg.dt_s));
}

ConfigError validate(const ControllerConfig& cfg) {
  switch (cfg.kind) {
    case ControllerKind::kFullModelGsta:
    case ControllerKind::kNominalGsta:
    case ControllerKind::kGstaTde:
    case ControllerKind::kPid:
    case ControllerKind::kGstaKnownInertia:
    case ControllerKind::kTdc:
      break;
    default:
      return ConfigError::kBadKind;
  }
  if (!positive(cfg.dt_s)) {
    return ConfigError::kBadPeriod;
  }
  if (!std::isfinite(cfg.tde_delay_s) || cfg.tde_delay_s < cfg.dt_s * (1.0 - 1e-9)) {
    return ConfigError::kBadDelay;
  }
  if (cfg.tde_delay_s / cfg.dt_s > static_cast<double>(kTdeMaxDelayPeriods) + 0.5 ||
      tde_delay_periods(cfg) > kTdeMaxDelayPeriods) {
    return ConfigError::kBadDelay;
  }
  if (!all_positive(cfg.gamma) || !gsta_gains_ok(cfg.gsta) || !pid_gains_ok(cfg.pid) ||
      !all_positive(cfg.tdc.kp) || !all_positive(cfg.tdc.kd)) {
    return ConfigError::kBadGain;
  }
  if (!all_non_negative(cfg.delta) || (cfg.delta.array() > 1.0).any()) {
    return ConfigError::kBadGain;
  }
  if (!all_positive(cfg.mbar) || !model_masses_ok(cfg.model)) {
    return ConfigError::kBadMass;
  }
  if (!(cfg.mhat.array() == 0.0).all() && !all_positive(cfg.mhat)) {
    return ConfigError::kBadMass;
  }
  if (!model_rest_ok(cfg.model)) {
    return ConfigError::kBadModel;
  }
  if (!non_negative_or_inf(cfg.force_limit) || !non_negative(cfg.windup_tolerance_n)) {
    return ConfigError::kBadLimit;
  }
  return ConfigError::kOk;
}

}  // namespace auv::control
