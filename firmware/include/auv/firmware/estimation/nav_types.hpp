// The navigation filter's vocabulary, shared by the filter (nav_filter.hpp) and its units (the
// prediction nav_prediction.hpp, the fusions nav_fusion.hpp, the output predictor
// nav_output_predictor.hpp): the state and its indices, the buffer capacities, the aids, the
// health verdicts, the configuration, the counters and the output. Declarations only.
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
  std::uint64_t accel_withdrawn = 0;      ///< accelerometer samples taken back (withdraw_accel)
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

}  // namespace auv::firmware
