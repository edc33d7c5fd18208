// The navigation filter's prediction (nav_filter.hpp): the state s and its covariance P carried
// over an interval through the buffered AHRS inputs (the IMU integration).
//
// The inputs wait in a NavImuRing (one entry per AHRS instant, its gyro and acceleration halves
// merged by time). An acceleration sample is the mean over the interval that ends at its time (an
// IMU's delta velocity over its output period), so it is held constant over that interval; the
// yaw rate is an instantaneous sample, interpolated linearly between samples:
//
//   d[x y]/dt = R(psi) [u v],  dz/dt = w,  dpsi/dt = r,       r = r_m - b_r
//   du/dt = a_x - b_ax + r v,  dv/dt = a_y - b_ay - r u,  dw/dt = a_z - b_az,  d b/dt = noise
//
// An acceleration older than imu_timeout_ms at the instant it would be used is not fresh: the
// prediction uses zero acceleration and accel_missing_noise (a constant-velocity model).
//
// The mean is integrated with the midpoint rule in steps of at most 20 ms; the covariance in equal
// sub-steps of at most kCovStepMaxMs with the u-v rotation exact, so the transition's eigenvalues
// keep magnitude 1 and no interval makes P grow exponentially. Pure and allocation-free: the
// ring is read, never changed.
#pragma once

#include <Eigen/Core>

#include "auv/control/timestamped_ring.hpp"
#include "auv/firmware/estimation/nav_types.hpp"

namespace auv::firmware {

/// One AHRS instant (its time is the ring entry's). A field the sample did not bring holds the
/// previous sample's value.
struct NavImuSample {
  double r_rad_s = 0.0;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  TimeNs accel_t_ns = 0;   ///< when `accel` was measured
  bool has_gyro = false;   ///< r_rad_s measured at the entry's time
  bool has_accel = false;  ///< accel measured at the entry's time
  bool any_accel = false;  ///< accel holds a measurement (this or an earlier sample's)
};
/// The buffered AHRS instants, strictly increasing in time.
using NavImuRing = control::TimestampedRing<NavImuSample, kNavImuCapacity>;

/// The inputs at one instant.
struct NavInput {
  double r_rad_s = 0.0;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  bool accel_fresh = false;  ///< accel measured within imu_timeout_ms
};

class NavPrediction {
 public:
  /// Takes imu_timeout_ms and the process noise densities from cfg.
  explicit NavPrediction(const NavFilterConfig& cfg);

  /// The inputs at t_ns: the yaw rate interpolated between the samples around it (held beyond the
  /// buffer), the acceleration of the first sample after it (its interval covers t_ns).
  NavInput input_at(const NavImuRing& imu, TimeNs t_ns) const;
  /// The inputs between samples a (at or before t_ns) and b (after it); either may be null.
  NavInput interpolate(const NavImuRing::Entry* a, const NavImuRing::Entry* b, TimeNs t_ns) const;
  /// The mean state s carried from t0 to t1 through the buffered inputs (piecewise: yaw rate
  /// linear, acceleration constant per sample interval; midpoint sub-steps of at most 20 ms).
  /// Nothing when t1 <= t0.
  void propagate_mean(const NavImuRing& imu, NavStateVec& s, TimeNs t0_ns, TimeNs t1_ns) const;
  /// One covariance step over dt with the Jacobian at s and input u: P <- F P F' + Q dt exactly
  /// (the sparse F applied, the u-v rotation by r dt exact). Nothing when dt is not positive.
  void propagate_cov(NavStateMat& p, const NavStateVec& s, const NavInput& u, double dt_s) const;
  /// The covariance from t0 to t1 through the buffered inputs, mean state s at t0: in equal
  /// sub-steps of at most kCovStepMaxMs, each with the Jacobian and input at its start (a scratch
  /// copy of the mean carried along), then symmetrised. Stable for any interval.
  void propagate_cov_through(const NavImuRing& imu, NavStateMat& p, NavStateVec s, TimeNs t0_ns,
                             TimeNs t1_ns) const;
  /// The imu_timeout_ms the prediction was built with, in ns.
  TimeNs imu_timeout_ns() const { return imu_timeout_ns_; }

 private:
  /// The inputs of sample s used at t_ns (its acceleration fresh when measured within the timeout).
  NavInput input_of(const NavImuSample& s, TimeNs t_ns) const;
  /// One segment: yaw rate linear from r0 to r1, acceleration constant.
  static void mean_step(NavStateVec& s, double r0_rad_s, double r1_rad_s,
                        const Eigen::Vector3d& accel, bool accel_fresh, double dt_s);

  TimeNs imu_timeout_ns_ = 0;
  TimeNs cov_step_ns_ = 0;  ///< kCovStepMaxMs
  double accel_noise_m_s2_rt_hz_ = 0.0;
  double accel_missing_noise_m_s2_rt_hz_ = 0.0;
  double accel_bias_noise_m_s3_rt_hz_ = 0.0;
  double gyro_noise_rad_s_rt_hz_ = 0.0;
  double gyro_bias_noise_rad_s2_rt_hz_ = 0.0;
  double position_noise_m_rt_s_ = 0.0;
};

/// True when s and p are finite, p's variances positive and p positive semi-definite (its
/// correlation matrix, with a 1e-9 allowance for rounding, has a Cholesky factor).
bool nav_numerically_sound(const NavStateVec& s, const NavStateMat& p);

}  // namespace auv::firmware
