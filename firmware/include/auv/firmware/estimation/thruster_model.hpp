// ThrusterModel: the firmware's estimate of the thrust the thrusters really deliver, so that the
// TDE learns from the force that acted on the vehicle, not from the setpoint (issue: a 50 ms
// thruster lag made GSTA+TDE worse than Delta = 0), a bounded lead of the setpoints, and the
// online identification of the thrusters' time constant from ESC telemetry (docs/firmware.md,
// "Thruster lag model": a real thruster's lag is known to +-50 % at best).
//
// Each thruster is a first-order lag  tau dT/dt = T_cmd - T  driven by the setpoint held over
// the control period. apply() returns the MEAN generalized force B * T over the period that
// starts now (what the TDE pairs with the mean acceleration over that period, tde.hpp):
//   mean T = T_cmd + (T0 - T_cmd) w,  w = (tau / Ts) (1 - e^{-Ts/tau}),
//   T(Ts)  = T_cmd + (T0 - T_cmd) e^{-Ts/tau}
// A fresh ThrusterTelemetry value (the ESC's own thrust estimate, at most telemetry_timeout_ms
// old) replaces the model's state for that thruster at its reception time.
//
// Identification (docs/firmware.md, "Thruster lag model"): a bank of kLagGridSize first-order
// models per thruster, time constants log-spaced over [min/2, 2 max] of the configured
// uncertainty range, all driven by the setpoints actually sent and all reset to every telemetry
// sample. Each telemetry sample scores every model of its thruster's group (heave: |d_z| >= 0.5,
// else horizontal) by the squared error of its prediction from the previous sample (one-step
// prediction error), with exponential forgetting in time (memory_s). The group's estimate is the
// best model (refined by a parabola in log tau); its plausible interval is the set of models whose
// Gaussian log-likelihood ratio to the best, with a per-sample noise floor noise_n, is within
// kLagPlausibleLogLik. The estimate is used once the group has min_samples effective samples and
// an interval no wider than max_spread (upper / lower). Without such a telemetry estimate (no
// telemetry, or not yet), the same bank is scored from the measured acceleration
// (observe_acceleration(): each model's mean force over a period fitted, in its changes and per
// axis, to the filter's mean acceleration, with three more regressors that take out what is not
// thrust: the change of the velocity and of v |v| (linear and quadratic drag) and of the
// velocity product that couples the axis to the others (surge v r, sway u r, yaw u v: the
// Coriolis and added-mass terms of a turning vehicle); score 1 - R^2. Without the coupling term
// the horizontal fit of a spiral came out 49 % low for a 200 ms plant). Before either is usable,
// and when the scores have forgotten (telemetry stopped), the prior time constant is used.
//
// Lead: setpoint = T_alloc + c (T_alloc - T0), clamped to each thruster's limit. The full lead
// (mean thrust over the period = T_alloc) has c = w / (1 - w). Over-leading is the destructive
// direction: with telemetry resetting T0 to the measured thrust, one period maps the thrust error
// by p = d_p - (1 - d_p) c (d_p = e^{-Ts/tau_plant}), which leaves the unit circle (the setpoints
// flip sign every period) when c > (1 + d_p) / (1 - d_p), i.e. when the model is too slow for the
// plant (50 ms model, plant below 38 ms). So c is capped at (rho + d_s) / (1 - d_s) with
// rho = lead_pole_bound and d_s for the fastest plausible thruster (one grid step below the
// plausible interval, or the uncertainty range's minimum before identification): |p| <= rho for
// every plant at least that slow.
//
// Plausibility: a telemetry value that is non-finite, beyond the thruster's limit by more than
// the gate, or outside every model's prediction (and the setpoint) by more than the gate
// (telemetry_gate_fraction of the thruster's limit) is refused and counted. A first-order lag's
// output never leaves the hull of its past state and inputs, which those predictions span, so a
// thruster whose telemetry is refused kLagTelemetryFailCount times in a row does not report its
// thrust: its telemetry is marked failed (counted, telemetry_failed()), ignored from then on (the
// thrust is modelled from the setpoints, as without telemetry), and trusted again only after
// kLagTelemetryRecoverCount consecutive values consistent with that open-loop model (counted).
// The allocation keeps using the thruster: the telemetry failed, not necessarily the thruster.
//
// Real-time safety: allocation-free, exception-free, O(thrusters * kLagGridSize) per step.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "auv/control/types.hpp"
#include "auv/firmware/core/allocation.hpp"
#include "auv/hal/time.hpp"

namespace auv::firmware {

using hal::TimeNs;

inline constexpr std::size_t kLagGridSize = 20;
inline constexpr std::size_t kLagGroupCount = 2;
inline constexpr double kLagPlausibleLogLik = 2.0;  ///< ~95 % for one parameter (chi2(1)/2)
inline constexpr int kLagTelemetryFailCount = 5;
inline constexpr int kLagTelemetryRecoverCount = 20;
/// Once the lag is identified from telemetry, a value must lie within this many noise sigmas
/// (ThrusterModelConfig::id_noise_n) of what the plausible models predict.
inline constexpr double kLagTelemetryGateSigmas = 4.0;

enum class LagGroup : std::uint8_t { kHeave = 0, kHorizontal = 1 };
std::string_view to_string(LagGroup g);

struct ThrusterModelConfig {
  double time_constant_s = 0.05;        ///< prior first-order lag; 0 = none (no model, no lead)
  double time_constant_min_s = 0.025;   ///< uncertainty range of the real lag: the lead is safe
  double time_constant_max_s = 0.2;     ///<   down to min before identification; grid min/2..2 max
  double telemetry_timeout_ms = 300.0;  ///< older ESC telemetry is ignored
  bool use_telemetry = true;
  /// Lead the setpoints (capped: see above). Off: the setpoint is the allocated thrust.
  bool lag_compensation = false;
  bool identify = true;  ///< identify the lag from telemetry (needs use_telemetry)
  /// Without telemetry: identify it from the measured acceleration (observe_acceleration()).
  bool identify_from_acceleration = true;
  double id_memory_s = 10.0;      ///< exponential memory of the identification scores
  double id_noise_n = 2.0;        ///< telemetry noise floor per sample (N, 1 sigma)
  double id_min_samples = 20.0;   ///< effective scored samples before an estimate is used
  double id_max_spread = 2.0;     ///< plausible interval upper / lower at most this to be used
  double lead_pole_bound = 0.85;  ///< rho in (0, 1): the lead's worst-case loop pole
  double telemetry_gate_fraction = 0.1;  ///< plausibility margin, fraction of max_thrust_n
};

struct ThrusterModelCounters {
  std::uint64_t telemetry_used = 0;          ///< telemetry samples that corrected the model
  std::uint64_t telemetry_rejected = 0;      ///< bad index, non-finite, or from the future
  std::uint64_t telemetry_implausible = 0;   ///< beyond the thruster's limit
  std::uint64_t telemetry_inconsistent = 0;  ///< outside every model's prediction
  std::uint64_t telemetry_late = 0;          ///< received before the model's last update
  std::uint64_t telemetry_failed = 0;        ///< thrusters marked failed (kLagTelemetryFailCount)
  std::uint64_t telemetry_ignored = 0;       ///< values of a failed thruster, not used
  std::uint64_t telemetry_recovered = 0;     ///< failed thrusters trusted again
  std::uint64_t telemetry_scored = 0;        ///< samples that scored the identification bank
  /// Values beyond the first for one thruster within one step (a second sender, a stray that
  /// passed the link check): the one closest to the model's prediction is kept.
  std::uint64_t telemetry_duplicates = 0;
};

/// One group's lag as the firmware uses it now.
struct LagEstimate {
  double tau_s = 0.05;   ///< time constant of the model in use (delivered force, lead)
  double best_s = 0.05;  ///< the bank's best time constant (whether used or not)
  double lower_s = 0.0;  ///< plausible interval of the bank (grid points)
  double upper_s = 0.0;
  double safe_s = 0.025;           ///< the fastest thruster the lead is made safe for
  double lead_gain = 0.0;          ///< c in setpoint = T + c (T - T0)
  double confidence = 0.0;         ///< 0: nothing known .. 1: one grid point, enough samples
  double samples = 0.0;            ///< effective (forgotten) scored samples
  bool identified = false;         ///< tau_s is the identified value (else the prior)
  bool from_acceleration = false;  ///< identified from the acceleration, not telemetry
  bool has_thrusters = false;      ///< the group has at least one thruster
};

class ThrusterModel {
 public:
  ThrusterModel(const ThrusterModelConfig& cfg, const ThrustAllocator& allocator, double period_s);

  /// ESC telemetry for thruster i received at rx_ns (its thrust estimate at that instant).
  void on_telemetry(std::size_t thruster, double thrust_n, bool armed, TimeNs rx_ns);
  /// The setpoints to send for the allocated thrust (lag_compensation), from the model's state
  /// now (call before apply(), with the same now_ns, after this step's on_telemetry()).
  ThrustVec compensate(const ThrustVec& allocated_n, TimeNs now_ns);
  /// Setpoints sent now (zero when not armed); returns the mean generalized force over the
  /// coming period and advances the model to now under the previous setpoints.
  control::Vec4 apply(const ThrustVec& setpoint_n, TimeNs now_ns);
  /// The measured mean body acceleration d xi2/dt over the period before the last one,
  /// [now - 2 Ts, now - Ts] (the filter's NavOutput::settled_body_acc: fully measured, where the
  /// last period's mean is partly extrapolated): scores the bank's mean forces over that period
  /// by their correlation with it (changes from period to period, per axis: the unknown inertia
  /// drops out). Call once per step before apply(); used when telemetry gives no estimate.
  /// body_vel (at now - Ts, the period's end) lets the fit take out the drag's and the axis
  /// coupling's share of the acceleration's changes.
  void observe_acceleration(const control::Vec4& body_acc, const control::Vec4& body_vel,
                            bool valid, TimeNs now_ns);
  /// The modelled thrust of every thruster at the end of the coming period.
  const ThrustVec& thrust_n() const { return thrust_end_n_; }
  const ThrusterModelCounters& counters() const { return counters_; }
  const LagEstimate& estimate(LagGroup g) const { return est_[static_cast<std::size_t>(g)]; }
  LagGroup group_of(std::size_t thruster) const { return group_[thruster]; }
  /// Thruster i's telemetry is marked failed (refused kLagTelemetryFailCount times in a row).
  bool telemetry_failed(std::size_t thruster) const {
    return thruster < kMaxThrusters && failed_[thruster];
  }
  /// The identification grid's time constants (ascending).
  const std::array<double, kLagGridSize>& grid_s() const { return grid_s_; }
  void reset();

 private:
  using Bank = std::array<double, kLagGridSize>;
  ThrusterModelConfig cfg_;
  const ThrustAllocator& allocator_;
  double period_s_;
  TimeNs period_ns_;
  std::array<double, kLagGridSize> grid_s_{};
  std::array<double, kLagGridSize> grid_decay_{};  ///< e^{-Ts/tau_i}
  std::array<LagGroup, kMaxThrusters> group_{};
  // Per thruster: every model's thrust at state_ns_ under the setpoint held since then.
  std::array<Bank, kMaxThrusters> bank_n_{};
  std::array<double, kMaxThrusters> model_n_{};  ///< the model in use (tau_s of its group)
  std::array<double, kMaxThrusters> held_n_{};   ///< the setpoint held since the last apply()
  std::array<TimeNs, kMaxThrusters> state_ns_{};
  std::array<int, kMaxThrusters> refused_in_row_{};
  /// Telemetry failed, and the consistent values in a row since (recovery). Kept by reset(): a
  /// new time base does not make an ESC's reports true.
  std::array<bool, kMaxThrusters> failed_{};
  std::array<int, kMaxThrusters> consistent_in_row_{};
  ThrustVec thrust_end_n_;
  // Per group: the forgotten squared prediction errors and the forgotten sample count.
  std::array<Bank, kLagGroupCount> score_{};
  std::array<double, kLagGroupCount> weight_{};
  std::array<LagEstimate, kLagGroupCount> est_{};
  /// Per group: the plausible interval's grid indices when identified from telemetry (the
  /// models a value is checked against; absorb_one()).
  std::array<std::size_t, kLagGroupCount> plausible_lo_{};
  std::array<std::size_t, kLagGroupCount> plausible_hi_{};
  std::array<bool, kLagGroupCount> telemetry_identified_{};
  // Acceleration identification: every model's mean generalized force over the period that
  // started at the last apply(), the previous (acceleration, force, other regressors) values,
  // and per axis the forgotten sums of products of their changes (a = the acceleration, f = a
  // model's force, z = the kAccOtherRegressors regressors that are not thrust).
  std::array<control::Vec4, kLagGridSize> pending_force_{};  ///< from the last apply()
  std::array<control::Vec4, kLagGridSize> settled_force_{};  ///< from the apply() before it
  bool settled_valid_ = false;
  std::array<control::Vec4, kLagGridSize> prev_force_{};
  control::Vec4 prev_acc_ = control::Vec4::Zero();
  bool pending_valid_ = false;
  bool prev_valid_ = false;
  control::Vec4 prev_vel_ = control::Vec4::Zero();  ///< body velocity at the last step
  int vel_steps_ = 0;
  static constexpr std::size_t kAccOtherRegressors = 3;  ///< drag v, drag v|v|, axis coupling
  using OtherVec = Eigen::Matrix<double, kAccOtherRegressors, 1>;
  using OtherMat = Eigen::Matrix<double, kAccOtherRegressors, kAccOtherRegressors>;
  std::array<OtherVec, 4> prev_other_{};
  std::array<double, 4> acc_saa_{};
  std::array<OtherVec, 4> acc_saz_{};
  std::array<OtherMat, 4> acc_szz_{};
  std::array<Bank, 4> acc_saf_{};
  std::array<Bank, 4> acc_sff_{};
  std::array<std::array<OtherVec, kLagGridSize>, 4> acc_sfz_{};
  double acc_weight_ = 0.0;
  // Per group: 1 - R^2 of every model, refreshed once per observed period (the fits are the
  // costly part: kLagGridSize x axes small least-squares solves), and whether it is usable.
  std::array<Bank, kLagGroupCount> acc_resid_{};
  std::array<bool, kLagGroupCount> acc_resid_ok_{};
  std::array<double, kMaxThrusters> telemetry_n_{};
  std::array<TimeNs, kMaxThrusters> telemetry_rx_ns_{};
  std::array<bool, kMaxThrusters> telemetry_new_{};
  std::array<bool, kMaxThrusters> telemetry_armed_{};
  TimeNs last_apply_ns_ = 0;
  bool applied_ = false;
  ThrusterModelCounters counters_{};

  void absorb_telemetry(TimeNs now_ns);
  void absorb_one(std::size_t k, TimeNs now_ns, TimeNs timeout_ns);
  /// How far a value z of thruster k received at rx_ns lies outside what its lag models allow
  /// (0: consistent; infinite: non-finite or beyond the limit); fills every model's prediction.
  double excess_n(std::size_t k, double z, TimeNs rx_ns, Bank& pred) const;
  void update_estimate(std::size_t g);
  /// Forgets the scores, weights and acceleration sums by e^{-(now - last apply) / id_memory_s}
  /// (nothing before the first apply() or when time did not advance).
  void forget_until(TimeNs now_ns);
  /// Every grid model's mean generalized force over the coming period under `setpoint_n` (from
  /// the bank advanced to now): the pending forces observe_acceleration() scores next period.
  void pend_bank_forces(const ThrustVec& setpoint_n);
  /// Refits every model of the acceleration bank for the groups that need it (after new sums).
  void refresh_acceleration_fit();
  /// The acceleration bank's best time constant and interval for group g; false if none.
  bool acceleration_estimate(std::size_t g, double& best_s, std::size_t& lo, std::size_t& hi) const;
  /// R^2 of axis a's acceleration changes fitted by model i's force and the other regressors,
  /// with the force's coefficient > 0 and the drag's <= 0; negative if no such fit exists.
  double axis_fit_r2(std::size_t a, std::size_t i) const;
  /// The best of a residual per grid model (all >= 0) with n effective samples: its index, the
  /// plausible interval [lo, hi] (within kLagPlausibleLogLik of the best) and the best refined
  /// by a parabola through the log residuals in log tau. All-zero residuals (nothing scored):
  /// the whole grid, unrefined.
  struct GridFit {
    std::size_t lo = 0;
    std::size_t hi = 0;
    double best_s = 0.0;
  };
  GridFit fit_grid(const Bank& resid, double n) const;
  /// Confidence of a fit over [lo, hi] from n samples: the sample count against min_samples
  /// times how much of the grid's log span the interval excludes.
  double fit_confidence(double n, std::size_t lo, std::size_t hi) const;
  double bank_decay(std::size_t i, TimeNs dt_ns) const;
  /// The in-use model's thrust of thruster k at t_ns (>= state_ns_[k]).
  double model_at(std::size_t k, TimeNs t_ns) const;
};

}  // namespace auv::firmware
