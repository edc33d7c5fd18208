// The tracking controllers of the paper and the PID baseline, behind one allocation-free facade.
//
// Contract for every controller here:
//   - constructed once at start-up from a ControllerConfig (which is validated: see validate());
//   - update() is called exactly once per sampling period dt_s, with the reference and the state
//     estimate for that instant; it performs no heap allocation, no I/O, never throws;
//   - report_applied() may be called after update() with the force the actuators really produced
//     (after allocation and saturation); anti-windup and the TDE history then use it. When it is
//     not called, the controller's own (limited) output is taken as applied;
//   - a non-finite input or output gives ControlOutput::valid == false and zero force, and leaves
//     the integrators (GSTA lambda, PID integral) untouched; the TDE history records the period as
//     a gap (no velocity sample, zero force), so no non-finite value ever enters it.
#pragma once

#include <cstdint>
#include <string_view>

#include "auv/control/types.hpp"

namespace auv::control {

enum class ControllerKind : std::uint8_t {
  kFullModelGsta = 0,     ///< eq 31: oracle, knows the true M and G(xi2)
  kNominalGsta = 1,       ///< eq 35, the paper's nominal law: no hydrodynamic model, Mhat = Mbar
  kGstaTde = 2,           ///< eq 46: GSTA + time-delay estimate of H
  kPid = 3,               ///< baseline: per-axis PID on the inertial error, mapped to body forces
  kGstaKnownInertia = 4,  ///< eq 35 given the model's M (added mass included): not the paper's
  kTdc = 5,               ///< peer baseline: time-delay control of Kim et al. 2016 (tdc.hpp)
};

/// Stable lower-case names used in config files, CSV columns and CAN telemetry docs:
/// "full_model", "nominal_gsta", "gsta_tde", "pid", "gsta_known_inertia", "tdc". The CAN select
/// command and ControllerStatus carry these ids 0-5 (protocol/auv.dbc, Command.controller).
std::string_view to_string(ControllerKind kind);
/// Every kind, in id order.
inline constexpr ControllerKind kAllControllerKinds[] = {
    ControllerKind::kFullModelGsta, ControllerKind::kNominalGsta,      ControllerKind::kGstaTde,
    ControllerKind::kPid,           ControllerKind::kGstaKnownInertia, ControllerKind::kTdc};
bool parse_controller_kind(std::string_view name, ControllerKind& out);

struct GstaGains {
  Vec4 k1 = Vec4::Constant(3.0);  ///< Table 2
  Vec4 k2 = Vec4::Constant(5.0);  ///< Table 2
  /// Not in the paper; [x, y, z, yaw]. mu1 = 2 (heave 1): with Table 2's Mbar (0.29-0.51 of M)
  /// GSTA+TDE needs it to track the Ts = 50 ms spiral within 5 cm; certifies (Remark 8) a
  /// perturbation derivative up to 5.7 (heave 1.4) m/s^3 or rad/s^3. docs/control.md section 9.
  Vec4 mu1 = (Vec4() << 2.0, 2.0, 1.0, 2.0).finished();
  /// Not in the paper; [x, y, z, yaw]. mu2 = 3 (heave 2): linear part w_n = 6.7 (4.5) rad/s,
  /// k1 mu2 Ts = 0.9 (0.6) at Ts = 100 ms, below the Euler limit 1. Heave is decoupled and its H
  /// is near constant on the paper's paths, so it keeps the lower gains (less chattering).
  Vec4 mu2 = (Vec4() << 3.0, 3.0, 2.0, 3.0).finished();
};

/// PID baseline: F = J^-1 (kp e + ki int(e) + kd de [+ m_ff ddzeta1_d]), gains in force units.
/// Defaults: per-axis triple pole at 2 rad/s on m s^2 (kp = 3 m w^2, ki = m w^3, kd = 3 m w) with
/// the Table 1 masses and I_r; see docs/control.md for the choice of w.
struct PidGains {
  Vec4 kp = (Vec4() << 4698.0, 8323.2, 7675.2, 1628.4).finished();  ///< N/m (N m/rad for yaw)
  Vec4 ki = (Vec4() << 3132.0, 5548.8, 5116.8, 1085.6).finished();  ///< N/(m s) (N m/(rad s))
  Vec4 kd = (Vec4() << 2349.0, 4161.6, 3837.6, 814.2).finished();   ///< N/(m/s) (N m/(rad/s))
  Vec4 integral_limit = Vec4::Constant(2.0);                        ///< |int(e)| clamp, m s (rad s)
  /// Optional acceleration feedforward J^-1 (m_ff ddzeta1_d), kg (kg m^2); zero = pure PID (the
  /// default baseline). Setting it to a mass estimate gives an ArduSub-like PID + feedforward.
  Vec4 feedforward_mass_kg = Vec4::Zero();
};

/// TDC baseline (Kim et al. 2016): e'' + kd e' + kp e = 0 per axis under an exact estimate.
/// Defaults: a critically damped double pole at w = 0.75 / Ts for the default Ts = 50 ms, i.e.
/// w = 15 rad/s (kp = w^2, kd = 2 w); the Ts = 100 ms scenarios use w = 7.5. Measured best of a
/// w sweep on the paper's spiral; docs/control.md, "TDC baseline".
struct TdcGains {
  Vec4 kp = Vec4::Constant(225.0);  ///< 1/s^2
  Vec4 kd = Vec4::Constant(30.0);   ///< 1/s
};

struct ControllerConfig {
  ControllerKind kind = ControllerKind::kGstaTde;
  double dt_s = 0.05;         ///< sampling period Ts
  Vec4 gamma = Vec4::Ones();  ///< Gamma of eq 29, 1/s
  GstaGains gsta{};
  Vec4 mbar = (Vec4() << 200.0, 200.0, 200.0, 50.0).finished();  ///< Mbar of eq 37, Table 2
  Vec4 delta = (Vec4() << 0.2, 0.1, 0.1, 0.1).finished();        ///< Delta of eq 46, Table 2
  double tde_delay_s = 0.2;  ///< h: rounded to a whole number of periods
  /// Nominal GSTA mass estimate; all zero = Mbar (the paper's nominal law knows no more than
  /// GSTA+TDE does). kGstaKnownInertia ignores it and uses the model's M.
  Vec4 mhat = Vec4::Zero();
  /// The controller's vehicle model: G and M of the full-model law, M of kGstaKnownInertia.
  /// The simulator may run a plant that differs from it (scenario [model_error]).
  VehicleParams model{};
  PidGains pid{};
  TdcGains tdc{};                   ///< kTdc only; it shares mbar and tde_delay_s with kGstaTde
  Vec4 force_limit = Vec4::Zero();  ///< |F_i| <= limit_i; zero or inf = no limit (paper)
  /// An axis counts as saturated for anti-windup when |requested - applied| exceeds this (N, N m):
  /// covers force quantisation on the wire when the firmware reports the applied force.
  double windup_tolerance_n = 0.1;
};

/// Why a config was refused; kOk when it is usable. Checked before construction.
enum class ConfigError : std::uint8_t {
  kOk = 0,
  kBadPeriod,  ///< dt_s not finite or <= 0
  kBadDelay,   ///< h < dt_s, or h / dt_s above the TDE history capacity
  kBadGain,    ///< a gain non-finite or out of range: K1, K2, Gamma > 0; mu1, mu2 >= 0 with
               ///< mu1 + mu2 > 0; 0 <= Delta <= 1; PID gains >= 0, integral limit > 0;
               ///< TDC kp, kd > 0
  kBadMass,    ///< a mass non-finite or <= 0 (mbar, model masses; mhat all zero or all > 0)
  kBadLimit,   ///< a force limit negative or NaN, or windup_tolerance_n negative or non-finite
  kBadKind,    ///< kind is not one of ControllerKind
  kBadModel,   ///< a VehicleParams damping negative or a field non-finite
};
/// Checks every field of cfg, whatever the kind (so switching kind never reveals a bad field).
ConfigError validate(const ControllerConfig& cfg);
std::string_view to_string(ConfigError err);

/// TDE delay in whole sampling periods: round(tde_delay_s / dt_s). Meaningful once validated.
int tde_delay_periods(const ControllerConfig& cfg);

/// Rejections counted by a controller (errors are counted, never thrown). Reach telemetry.
struct ControllerStats {
  std::uint32_t nonfinite_input = 0;       ///< update() calls refused for a non-finite input
  std::uint32_t nonfinite_output = 0;      ///< update() calls whose law produced a non-finite force
  std::uint32_t rejected_applied = 0;      ///< report_applied() calls refused (non-finite, no step)
  std::uint32_t saturated_steps = 0;       ///< update() calls where any axis hit force_limit
  std::uint32_t invalid_config_steps = 0;  ///< update() calls refused because validate() failed
};

/// The check every law's report_applied() makes before it takes `applied_force` as the force of
/// its last step: false, counted in stats.rejected_applied, when no step was taken yet or the
/// force is not finite; false, uncounted, after a refused step (it applied zero force and left no
/// integration to guard); true otherwise.
inline bool applied_force_usable(bool has_step, bool last_step_valid, const Vec4& applied_force,
                                 ControllerStats& stats) {
  if (!has_step || !applied_force.allFinite()) {
    ++stats.rejected_applied;
    return false;
  }
  return last_step_valid;
}

}  // namespace auv::control
