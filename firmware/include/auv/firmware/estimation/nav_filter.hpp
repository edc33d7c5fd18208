// NavFilter: the vehicle's navigation filter. An extended Kalman filter over
//
//   s = [x, y, z, psi, u, v, w, b_ax, b_ay, b_az, b_r]      (NavIndex)
//
// (inertial NED pose, body velocity, accelerometer biases, gyro bias), predicted from the AHRS's
// body-frame free acceleration a and yaw rate r_m at their own rate (AhrsMotion, Ahrs). An
// AhrsMotion sample is the mean acceleration over the interval since the previous one (an IMU's
// delta velocity over its output period), so it is integrated as constant over that interval;
// the yaw rate is an instantaneous sample, interpolated linearly:
//
//   d[x y]/dt = R(psi) [u v],  dz/dt = w,  dpsi/dt = r,       r = r_m - b_r
//   du/dt = a_x - b_ax + r v,  dv/dt = a_y - b_ay - r u,  dw/dt = a_z - b_az,  d b/dt = noise
//
// and corrected by the DVL velocity [u v w], the position fix [x y], pressure depth z and AHRS
// heading psi, each fused at the instant it was valid (its sample time), not when it arrived.
//
// Delayed fusion (the design of PX4's EKF2, written for this state): the filter's own state runs
// on a fusion horizon `fusion_delay_ms` behind the step time, where every measurement of a
// sensor whose latency is below that delay has already arrived. Inputs and measurements wait in
// fixed rings; each step(now) moves the horizon to now - delay through the buffered inputs,
// fusing each measurement on the way at its own time, then an output predictor carries a copy of
// the horizon state to `now` through the newer inputs (mean and covariance), which is what the
// controller gets. A measurement older than the horizon when it arrives is rejected and counted
// (its latency exceeds the configured delay); one stamped after `now` is rejected and counted.
//
// Without a position fix at initialisation the filter starts at x, y = 0 (the nav frame's
// horizontal origin is the vehicle's start position, 1-sigma init_position_m) once it has a DVL
// sample, and dead-reckons (NavHealth::kDeadReckoning: usable). A fix fused later corrects the
// horizon state at once, but its x, y correction reaches the output through a critically damped
// blend (fix_blend_time_s), so a jump in the fix never steps the controller's input; the blend's
// remaining offset c adds c c' to the output covariance.
//
// Robustness: every fusion is gated on the chi-square value of its normalized innovation (NIS)
// with per-dimension thresholds; a DVL sample above its gate is fused softly instead (its
// innovation covariance scaled by NIS / gate), the DVL being the only velocity aid. Consistency
// (docs/firmware.md): an aid rejected continuously for gate_reset_ms (the step test) or whose
// normalized innovation's CUSUM passes drift_alarm (the drift test) is marked inconsistent,
// counted and no longer fused; a marked DVL, depth or heading makes the health stale (the
// failsafe), a marked fix leaves x, y dead-reckoned. Numerics: the covariance is propagated in
// sub-steps of at most kCovStepMaxMs with the u-v rotation exact (the mean in steps of at most
// 20 ms), updated in Joseph form and kept symmetric; a non-finite state or covariance, a negative
// variance or a covariance that is not positive semi-definite resets the filter (NavHealth::kFault,
// counted). Without a measurement the covariance grows with the process noise; the health verdict
// (ok, degraded, stale) follows the position and velocity standard deviations and the age of the
// inputs, and feeds the firmware's failsafe through SensorFrontEnd::health(). Without AhrsMotion
// frames the prediction falls back to zero acceleration with accel_missing_noise (a
// constant-velocity model), and health is at best degraded.
//
// Real-time safety: allocation-free, exception-free; every member is O(buffer capacity) at worst,
// with fixed capacities (kNavImuCapacity, kNavMeasCapacity). Pure: time comes in as arguments.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "auv/control/types.hpp"
#include "auv/hal/time.hpp"

namespace auv::firmware {

using hal::TimeNs;

inline constexpr Eigen::Index kNavStates = 11;
using NavStateVec = Eigen::Matrix<double, kNavStates, 1>;
using NavStateMat = Eigen::Matrix<double, kNavStates, kNavStates>;

enum NavIndex : Eigen::Index {
  kNavX = 0,
  kNavY,
  kNavZ,
  kNavPsi,
  kNavU,
  kNavV,
  kNavW,
  kNavBax,
  kNavBay,
  kNavBaz,
  kNavBr,
};

/// IMU samples (Ahrs + AhrsMotion) the filter can hold: covers fusion_delay_ms + one period at
/// imu_max_rate_hz (checked by nav_config_error()).
inline constexpr std::size_t kNavImuCapacity = 256;
/// Pending measurements per aiding sensor (DVL, position, depth, heading). The heading comes
/// with every AHRS sample, so each aid's ring is sized like the IMU's: imu_max_rate_hz bounds
/// every sensor's rate.
inline constexpr std::size_t kNavMeasCapacity = 256;
/// The samples every ring holds (the smaller of the two).
inline constexpr std::size_t kNavRingCapacity = std::min(kNavImuCapacity, kNavMeasCapacity);
/// Samples a ring must hold for a horizon: the fusion window plus one period at the highest
/// rate, with a margin of four samples (jitter, the sample kept at the horizon). The loader
/// refuses a configuration above kNavRingCapacity (fusion_horizon.hpp names the key).
constexpr double nav_ring_samples(double fusion_delay_ms, double imu_max_rate_hz, double period_s) {
  return (fusion_delay_ms * 1e-3 + period_s) * imu_max_rate_hz + 4.0;
}

enum class NavAid : std::uint8_t { kDvl = 0, kPosition = 1, kDepth = 2, kHeading = 3 };
inline constexpr std::size_t kNavAidCount = 4;
/// Longest covariance propagation step, ms (the horizon's steps between fusions are shorter; the
/// output predictor's 400 ms take 4). Stability does not depend on it (propagate_cov); it keeps
/// the linearisation along a long interval, at a cost the loop can carry.
inline constexpr double kCovStepMaxMs = 100.0;
/// Consecutive gross samples (NavFilterConfig::gate_gross_factor) that mark an aid.
inline constexpr std::uint32_t kGrossSamples = 2;
std::string_view to_string(NavAid aid);

enum class NavHealth : std::uint8_t {
  kMissing = 0,   ///< not initialised (waiting for heading, depth, IMU and a DVL or a fix)
  kOk = 1,        ///< uncertainties below the degraded limits, inputs and every aid fresh
  kDegraded = 2,  ///< usable: an aid is missing or uncertainty above the degraded limit
  kStale = 3,     ///< not usable: uncertainty above the stale limit or no IMU input
  /// Usable, the normal case without an absolute fix: like kOk, but no position fix fused for
  /// position_aid_timeout_ms (or none yet): x, y are dead-reckoned from the filter's start
  /// (x, y = 0 there) or the last fix, and their uncertainty grows.
  kDeadReckoning = 4,
  /// Not usable: the filter found its own state or covariance non-finite, a variance negative or
  /// the covariance not positive semi-definite, and reset itself (NavCounters::numeric_resets);
  /// it stays here until it has re-initialised from fresh measurements.
  kFault = 5,
};
inline constexpr std::size_t kNavHealthCount = 6;
/// kOk, kDegraded and kDeadReckoning are usable by the controller.
constexpr bool usable(NavHealth h) {
  return h == NavHealth::kOk || h == NavHealth::kDegraded || h == NavHealth::kDeadReckoning;
}

/// An aid's standing with the filter's innovation monitor (docs/firmware.md, "Consistency").
enum class NavAidState : std::uint8_t {
  kOk = 0,
  /// Marked: its innovations failed the step test (above the NIS gate for gate_reset_ms) or the
  /// drift test (CUSUM of its normalized innovation above drift_alarm). No longer fused.
  kInconsistent = 1,
};
std::string_view to_string(NavAidState s);
std::string_view to_string(NavHealth h);

struct NavFilterConfig {
  /// Fusion horizon behind the step time: at least every sensor's worst age on arrival (its
  /// latency plus half its averaging window; fusion_horizon.hpp). Also the oldest sample
  /// accepted.
  double fusion_delay_ms = 150.0;
  /// Config only: fusion_delay_ms = "auto", derived by the loader from the sensors' ages
  /// (fusion_horizon.hpp); the filter reads fusion_delay_ms.
  bool fusion_delay_auto = false;
  /// Highest sample rate of any sensor (the AHRS's); sizes the check against kNavRingCapacity.
  double imu_max_rate_hz = 200.0;
  /// Acceleration input older than this (no AhrsMotion): predict with zero acceleration.
  double imu_timeout_ms = 50.0;
  /// Heading samples closer than this to the previously fused one are skipped (not an error).
  double heading_fusion_period_ms = 50.0;

  // Process noise (continuous white noise densities).
  double accel_noise_m_s2_rt_hz = 1.0e-3;
  double accel_missing_noise_m_s2_rt_hz = 0.5;  ///< constant-velocity fallback
  double accel_bias_noise_m_s3_rt_hz = 1.0e-4;
  double gyro_noise_rad_s_rt_hz = 2.5e-4;
  double gyro_bias_noise_rad_s2_rt_hz = 1.0e-5;
  /// Unmodelled kinematics (roll, pitch, lever arms): position random walk.
  double position_noise_m_rt_s = 5.0e-4;

  // Measurement noise, 1 sigma (include the wire's quantisation).
  double dvl_noise_m_s = 0.0032;
  /// The DVL's averaging window (its ping), ms, set by the loader from [time.dvl] window_ms: a
  /// sample stamped at t is the MEAN body velocity over [t - w/2, t + w/2], and the filter
  /// predicts it as such (v(t) plus the mean change over the window from the buffered AHRS
  /// inputs), not as the point velocity at t. 0: a point sample. [0, 1000].
  double dvl_window_ms = 0.0;
  double position_noise_m = 0.021;
  double depth_noise_m = 0.005;
  double heading_noise_rad = 0.003;

  /// NIS gates for 1, 2 and 3 dimensional innovations (chi-square quantiles; the defaults are
  /// p = 0.9999: a healthy sensor is rejected once in 10^4 samples).
  std::array<double, 3> gate_nis{15.13, 18.42, 21.11};
  /// A sensor rejected for this long without one accepted sample is marked inconsistent (the step
  /// test): the filter's covariance is honest, so a sensor that disagrees with it for this long
  /// is wrong or attacked (docs/firmware.md, "Consistency").
  double gate_reset_ms = 2000.0;
  /// The step test's fast path: kGrossSamples samples in a row with a NIS above gate_nis times
  /// this mark the aid at once (a gross error: the DVL 2 m/s off after 0.1 s of forged
  /// acceleration must not drive the vehicle for gate_reset_ms). 0 disables it.
  double gate_gross_factor = 100.0;
  /// The drift test: per aid and component, a two-sided CUSUM of the normalized innovation
  /// nu = y / sqrt(S) with slack drift_slack (the mean shift, in sigmas, that is tolerated) marks
  /// the aid inconsistent when it exceeds drift_alarm. 0 disables the test. 1.5, not 1: a
  /// noise-free DVL at 200 Hz whose acceleration input is an instantaneous sample (not the
  /// interval mean the filter assumes) has a normalized innovation biased by about 1 sigma, and
  /// a slack of 1 marked it after 468 samples (auv_firmware_alloc_tests, the longest horizon).
  double drift_slack = 1.5;
  double drift_alarm = 40.0;

  // Initial standard deviations (the state starts at the first measurements).
  /// Without a fix at the start the filter starts at x, y = 0 (the nav frame's horizontal origin
  /// is the vehicle's start position) with this 1-sigma: how well the start is known in the
  /// frame of the position fixes that may come later.
  double init_position_m = 0.02;
  double init_velocity_m_s = 0.3;
  double init_accel_bias_m_s2 = 0.05;
  double init_gyro_bias_rad_s = 0.005;

  // Health limits on the 1-sigma horizontal position and speed uncertainty.
  double position_degraded_m = 0.05;
  double position_stale_m = 0.5;
  double velocity_degraded_m_s = 0.03;
  double velocity_stale_m_s = 0.25;
  /// Velocity aiding (DVL) older than this makes the health degraded.
  double dvl_aid_timeout_ms = 1000.0;
  /// No position fix fused for this long: kDeadReckoning (usable; not a fault).
  double position_aid_timeout_ms = 5000.0;
  /// A position fix's correction of x, y reaches the output through a critically damped blend
  /// with this time constant (0: at once), so a jump in the fix never steps the controller's
  /// input; the blend's remaining offset is added to the output covariance.
  double fix_blend_time_s = 0.3;
};

/// Empty when the config is usable with the control period `period_s`; else the offending key.
std::string_view nav_config_error(const NavFilterConfig& cfg, double period_s);

/// The filter's counters: 64-bit, kept across reset() and across a new time base (the totals of
/// the whole run, as the refusal totals).
struct NavCounters {
  std::array<std::uint64_t, kNavAidCount> fused{};
  std::array<std::uint64_t, kNavAidCount> rejected_gate{};  ///< NIS above the gate
  std::array<std::uint64_t, kNavAidCount> rejected_late{};  ///< older than the horizon on arrival
  std::array<std::uint64_t, kNavAidCount> rejected_future{};
  std::array<std::uint64_t, kNavAidCount> rejected_order{};    ///< not after the previous sample
  std::array<std::uint64_t, kNavAidCount> rejected_invalid{};  ///< non-finite or absurd value
  std::array<std::uint64_t, kNavAidCount> overflow{};          ///< ring full: newest dropped
  std::array<std::uint64_t, kNavAidCount> withdrawn{};  ///< taken back before fusion (withdraw)
  /// Marked inconsistent by the step test (rejected for gate_reset_ms) or the drift test.
  std::array<std::uint64_t, kNavAidCount> step_alarms{};
  std::array<std::uint64_t, kNavAidCount> drift_alarms{};
  /// Samples of a marked aid that were not fused (the innovation still monitored).
  std::array<std::uint64_t, kNavAidCount> rejected_inconsistent{};
  /// Resets of the whole filter on a non-finite state or covariance, a negative variance or a
  /// covariance that is not positive semi-definite (NavHealth::kFault until re-initialised).
  std::uint64_t numeric_resets = 0;
  /// Largest NIS of each aid's samples and largest drift statistic (the margins to the step
  /// test's gate and to drift_alarm a clean run keeps; docs/firmware.md).
  std::array<double, kNavAidCount> nis_max{};
  std::array<double, kNavAidCount> drift_max{};
  /// DVL samples above the gate fused with a scaled covariance (also in rejected_gate).
  std::uint64_t soft_gated = 0;
  std::uint64_t heading_skipped = 0;  ///< heading_fusion_period_ms
  std::uint64_t imu_samples = 0;
  std::uint64_t imu_rejected = 0;       ///< late, future, out of order or non-finite
  std::uint64_t imu_rejected_late = 0;  ///< of imu_rejected: older than the horizon on arrival
  std::uint64_t imu_overflow = 0;
  std::uint64_t started_without_fix = 0;  ///< initialised at x, y = 0 (no fix at the start)
};

/// The filter's answer at the step time.
struct NavOutput {
  control::StateEstimate estimate{};  ///< pose, body velocity and (when has_body_acc) d xi2/dt
  /// Covariance of [x, y, z, psi, u, v, w, r] at now (r's variance from the gyro bias and noise).
  Eigen::Matrix<double, 8, 8> covariance = Eigen::Matrix<double, 8, 8>::Zero();
  NavHealth health = NavHealth::kMissing;
  double position_sigma_m = 0.0;    ///< sqrt(var x + var y)
  double velocity_sigma_m_s = 0.0;  ///< sqrt(var u + var v + var w)
  /// A position fix fused within position_aid_timeout_ms (else x, y are dead-reckoned).
  bool absolute_position = false;
  /// Part of the fix corrections not yet blended into the output (x, y, m; fix_blend_time_s).
  Eigen::Vector2d fix_blend_m = Eigen::Vector2d::Zero();
  /// The mean d xi2/dt over the period before the last one, [now - 2 Ts, now - Ts], and the body
  /// velocity at its end: measured by AHRS samples over the whole interval (the last period's
  /// mean is partly extrapolated from the newest sample, a delay that biases what is fitted to
  /// it). Valid when the AHRS has a sample at or after now - Ts and the horizon is behind
  /// now - 2 Ts.
  bool has_settled_acc = false;
  control::Vec4 settled_body_acc = control::Vec4::Zero();
  control::Vec4 settled_body_vel = control::Vec4::Zero();
  /// Each aid's standing with the innovation monitor (NavAid order).
  std::array<NavAidState, kNavAidCount> aid_state{};
};

class NavFilter {
 public:
  /// Precondition: nav_config_error(cfg, period_s).empty().
  NavFilter(const NavFilterConfig& cfg, double period_s);
  NavFilter() : NavFilter(NavFilterConfig{}, 0.05) {}

  /// Each returns false when the sample was rejected (and counted). `now_ns` is the step time
  /// the sample is handed over in; sample times must be <= now_ns. Samples of one sensor must
  /// come in increasing time order.
  bool on_gyro(TimeNs t_ns, double yaw_rate_rad_s, TimeNs now_ns);
  /// Body free acceleration at t_ns; pairs with the gyro sample of the same time when it exists.
  bool on_accel(TimeNs t_ns, const Eigen::Vector3d& accel_m_s2, TimeNs now_ns);
  bool on_dvl(TimeNs t_ns, const Eigen::Vector3d& body_vel_m_s, TimeNs now_ns);
  bool on_position(TimeNs t_ns, double x_m, double y_m, TimeNs now_ns);
  bool on_depth(TimeNs t_ns, double depth_m, TimeNs now_ns);
  bool on_heading(TimeNs t_ns, double heading_rad, TimeNs now_ns);
  /// Takes back the newest measurement of `aid` if it was taken at t_ns and is not fused yet (a
  /// stray the link found out: SensorFrontEnd::withdraw_last); the aid's order rule then judges
  /// the next one against the measurement before it. False when there is nothing to take back.
  bool withdraw(NavAid aid, TimeNs t_ns);

  /// Moves the horizon to now_ns - fusion_delay, fusing what is due, and returns the output at
  /// now_ns. Call once per control step with non-decreasing times.
  NavOutput step(TimeNs now_ns);

  bool initialised() const { return initialised_; }
  const NavFilterConfig& config() const { return cfg_; }
  const NavCounters& counters() const { return counters_; }
  /// The horizon state and covariance (tests, logs).
  const NavStateVec& horizon_state() const { return s_; }
  const NavStateMat& horizon_covariance() const { return p_; }
  NavAidState aid_state(NavAid aid) const { return aid_state_[static_cast<std::size_t>(aid)]; }
  /// The drift test's larger CUSUM of each aid (max over components and both signs; tests, logs).
  double drift_statistic(NavAid aid) const;
  TimeNs horizon_time_ns() const { return t_h_ns_; }
  /// The mean of v(t + tau) - v(t) over tau in [-w/2, w/2] (w = dvl_window_ms) from the horizon
  /// state (taken as the state at t = t_ns) and the buffered inputs: what a window-averaged DVL
  /// sample differs from the point velocity by (the Coriolis term taken at v(t); trapezoids on
  /// kDvlWindowSteps per half). Zero when dvl_window_ms = 0. Public for the tests.
  Eigen::Vector3d dvl_window_offset(TimeNs t_ns) const;
  /// Back to the state before the first sample; the counters are kept.
  void reset();
  /// A filter built anew (a new time base) takes over the previous one's counters.
  void carry_counters(const NavCounters& c) { counters_ = c; }

 private:
  /// One AHRS instant. A field the sample did not bring holds the previous sample's value.
  struct ImuSample {
    TimeNs t_ns = 0;
    double r_rad_s = 0.0;
    Eigen::Vector3d accel = Eigen::Vector3d::Zero();
    TimeNs accel_t_ns = 0;   ///< when `accel` was measured
    bool has_gyro = false;   ///< r_rad_s measured at t_ns
    bool has_accel = false;  ///< accel measured at t_ns
    bool any_accel = false;  ///< accel holds a measurement (this or an earlier sample's)
  };
  struct Meas {
    TimeNs t_ns = 0;
    Eigen::Vector3d z = Eigen::Vector3d::Zero();
  };
  struct MeasRing {
    std::array<Meas, kNavMeasCapacity> items{};
    std::size_t head = 0;  ///< oldest
    std::size_t count = 0;
    TimeNs last_t_ns = 0;
    bool any = false;
    TimeNs before_last_t_ns = 0;  ///< last_t_ns before the newest push (withdraw)
    bool before_any = false;
  };
  /// Interpolated inputs at one instant.
  struct Input {
    double r_rad_s = 0.0;
    Eigen::Vector3d accel = Eigen::Vector3d::Zero();
    bool accel_fresh = false;
  };

  bool admit(NavAid aid, TimeNs t_ns, TimeNs now_ns, bool finite);
  bool push_meas(NavAid aid, TimeNs t_ns, const Eigen::Vector3d& z, TimeNs now_ns, bool finite);
  bool admit_imu(TimeNs t_ns, TimeNs now_ns, bool finite);
  /// The slot a gyro (gyro = true) or acceleration sample at t_ns goes into: the newest one when
  /// it is the same instant and lacks that half, else a new one holding the newest's values;
  /// nullptr (counted) when refused.
  ImuSample* imu_slot(TimeNs t_ns, TimeNs now_ns, bool finite, bool gyro);
  Input input_of(const ImuSample& s, TimeNs t_ns) const;
  Input interpolate(const ImuSample* a, const ImuSample* b, TimeNs t_ns) const;
  Input input_at(TimeNs t_ns) const;
  /// One segment: yaw rate linear from r0 to r1, acceleration constant (the covering sample's).
  void mean_step(NavStateVec& s, double r0_rad_s, double r1_rad_s, const Eigen::Vector3d& accel,
                 bool accel_fresh, double dt_s) const;
  /// Mean propagation of state s from t0 to t1 through the buffered inputs (piecewise linear).
  void propagate_mean(NavStateVec& s, TimeNs t0_ns, TimeNs t1_ns) const;
  /// Covariance propagation over dt with the Jacobian at s and input u (sparse, exact product;
  /// the u-v rotation by r exact, so the transition's eigenvalues keep magnitude 1).
  void propagate_cov(NavStateMat& p, const NavStateVec& s, const Input& u, double dt_s) const;
  /// Covariance from t0 to t1 through the buffered inputs, mean state s at t0: in equal
  /// sub-steps of at most kCovStepMaxMs, each with the Jacobian and the input at the sub-step's
  /// start (a scratch copy of the mean is carried along). Stable for any interval (the
  /// transition's eigenvalues have magnitude 1, propagate_cov); the sub-steps keep the
  /// linearisation along the path when psi and r change over a long one.
  void propagate_cov_through(NavStateMat& p, NavStateVec s, TimeNs t0_ns, TimeNs t1_ns) const;
  /// True when s and p are finite, p's variances positive and p positive semi-definite (its
  /// correlation matrix, with a 1e-9 allowance for rounding, has a Cholesky factor).
  static bool numerically_sound(const NavStateVec& s, const NavStateMat& p);
  /// The whole filter back to uninitialised, the counters kept (numeric_resets counted).
  void fault_reset();
  /// The drift test on one fused aid's innovation (y, diag S); true when it raised the alarm.
  template <int N>
  bool drift_test(NavAid aid, const Eigen::Matrix<double, N, 1>& y,
                  const Eigen::Matrix<double, N, N>& s);
  void mark_inconsistent(NavAid aid, bool drift);
  void predict_horizon_to(TimeNs t_ns);
  /// The fusion horizon up to `target`: every queued measurement at or before it, oldest first
  /// over all aids (heading decimated), each after the prediction to its time; then the
  /// prediction to `target`.
  void fuse_to(TimeNs target);
  /// Output predictor pieces, all on copies of the horizon state (the filter is not changed):
  /// the settled body acceleration and velocity over the period before last, when it is fully
  /// measured (out.settled_*);
  void settle(TimeNs now_ns, TimeNs period_ns, TimeNs t_prev, TimeNs t_settled,
              NavOutput& out) const;
  /// the yaw rate carried from the newest AHRS sample to now and the variances of both
  /// extrapolations (yaw rate, u/v/w);
  void extrapolate_ahrs(TimeNs now_ns, control::StateEstimate& e, double& r_extrapolation_var,
                        Eigen::Vector3d& v_extrapolation_var) const;
  /// the output covariance of [x y z psi u v w r] (r = r_m - b_r) with the gyro noise and the
  /// extrapolation variances.
  void output_covariance(const NavStateMat& p_now, double r_extrapolation_var,
                         const Eigen::Vector3d& v_extrapolation_var, NavOutput& out) const;
  void fuse(NavAid aid, const Meas& m);
  template <int N>
  /// soft: above the gate the measurement is still fused, with its innovation covariance
  /// scaled by NIS / gate (the update shrinks as the innovation grows: a gross outlier moves
  /// nothing), counted in soft_gated; it still returns false (the reset timer runs).
  bool update(const Eigen::Matrix<double, N, 1>& innovation,
              const Eigen::Matrix<double, N, kNavStates>& h, const Eigen::Matrix<double, N, N>& r,
              NavAid aid, bool soft = false);
  /// Records a fix's correction of the horizon x, y (from `before`) in the output blend.
  void blend_fix(const NavStateVec& before);
  /// Advances the output blend to now_ns.
  void advance_blend(TimeNs now_ns);
  bool try_initialise(TimeNs target_ns);
  void drop_older_than(TimeNs t_ns);
  void trim_imu(TimeNs keep_from_ns);
  NavHealth health(TimeNs now_ns, const NavOutput& out) const;

  NavFilterConfig cfg_;
  double period_s_ = 0.05;
  TimeNs delay_ns_ = 0;
  TimeNs imu_timeout_ns_ = 0;
  TimeNs cov_step_ns_ = 0;  ///< kCovStepMaxMs

  std::array<ImuSample, kNavImuCapacity> imu_{};
  std::size_t imu_head_ = 0;  ///< oldest
  std::size_t imu_count_ = 0;
  TimeNs last_accel_ns_ = 0;
  bool any_accel_ = false;

  std::array<MeasRing, kNavAidCount> meas_{};
  std::array<TimeNs, kNavAidCount> last_accept_ns_{};
  std::array<TimeNs, kNavAidCount> first_reject_ns_{};
  std::array<bool, kNavAidCount> rejecting_{};
  TimeNs last_heading_fused_ns_ = 0;
  bool heading_fused_ = false;
  TimeNs last_dvl_fused_ns_ = 0;
  bool dvl_fused_ = false;
  TimeNs last_fix_fused_ns_ = 0;
  bool fix_fused_ = false;
  /// Output blend of the fix corrections (world x, y): the output is the state minus blend_m_;
  /// blend_m_ decays as a critically damped system (rate blend_rate_m_s_).
  Eigen::Vector2d blend_m_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d blend_rate_m_s_ = Eigen::Vector2d::Zero();
  TimeNs blend_ns_ = 0;

  std::array<NavAidState, kNavAidCount> aid_state_{};
  std::array<std::uint32_t, kNavAidCount> gross_run_{};  ///< consecutive gross samples
  /// Drift test CUSUMs per aid, component (up to 3) and sign (+, -).
  std::array<std::array<std::array<double, 2>, 3>, kNavAidCount> cusum_{};

  bool initialised_ = false;
  bool faulted_ = false;  ///< reset by a numeric fault, not yet re-initialised (kFault)
  TimeNs t_h_ns_ = 0;
  NavStateVec s_ = NavStateVec::Zero();
  NavStateMat p_ = NavStateMat::Zero();
  NavCounters counters_{};
};

}  // namespace auv::firmware
