// The navigation filter's output predictor (nav_filter.hpp): what the controller gets at the step
// time `now`, from the filter's state on its fusion horizon (fusion_delay_ms behind now).
//
// NavOutputPredictor carries a copy of the horizon state and covariance to now through the
// buffered AHRS inputs that are newer than the horizon (the filter is not changed): the pose and
// body velocity at now, the mean d xi2/dt over the last period, the settled acceleration and
// velocity over the period before it (when that period is fully measured), the yaw rate carried
// from the newest AHRS sample to now, and the covariance of [x y z psi u v w r] with the
// extrapolations' variances. NavFixBlend lets a position fix's correction of x, y reach the
// output through a critically damped blend (fix_blend_time_s) instead of a step, and adds its
// remaining offset c c' to the output covariance. Pure and allocation-free.
#pragma once

#include <Eigen/Core>

#include "auv/control/types.hpp"
#include "auv/firmware/estimation/nav_prediction.hpp"
#include "auv/firmware/estimation/nav_types.hpp"

namespace auv::firmware {

class NavOutputPredictor {
 public:
  /// Takes imu_timeout_ms and the gyro noise from cfg; period_s is the control period.
  NavOutputPredictor(const NavFilterConfig& cfg, double period_s);

  /// The output at now_ns from the horizon state (s_h, p_h) at t_h_ns (<= now_ns): fills
  /// out.estimate, out.covariance, out.velocity_sigma_m_s and out.settled_* (not the blend, the
  /// position sigma, the aids or the health). False when the state or covariance carried to now
  /// is not numerically sound (nav_numerically_sound); out.settled_* may then be filled already.
  bool predict(const NavPrediction& prediction, const NavImuRing& imu, const NavStateVec& s_h,
               const NavStateMat& p_h, TimeNs t_h_ns, TimeNs now_ns, NavOutput& out) const;

  // The pieces of predict(), public for their tests.

  /// The settled body acceleration and velocity over the period before last, [t_settled, t_prev]
  /// = [now - 2 Ts, now - Ts], into out.settled_* (has_settled_acc) when it is fully measured:
  /// the horizon at or before its start, t_prev a whole period before now and an AHRS sample at
  /// or after t_prev. Otherwise out is left as it is.
  void settle(const NavPrediction& prediction, const NavImuRing& imu, const NavStateVec& s_h,
              TimeNs t_h_ns, TimeNs now_ns, TimeNs t_prev, TimeNs t_settled, NavOutput& out) const;
  /// With a body acceleration in e: the yaw rate carried from the newest AHRS sample to now with
  /// e.body_acc(3) (the age clamped to imu_timeout_ms), and the variances of both
  /// extrapolations: a third of the yaw-rate step's square, and for u, v, w the newest
  /// sample-to-sample change of the acceleration times the age, squared, over three.
  void extrapolate_ahrs(const NavImuRing& imu, TimeNs now_ns, control::StateEstimate& e,
                        double& r_extrapolation_var, Eigen::Vector3d& v_extrapolation_var) const;
  /// The covariance of [x y z psi u v w r] (r = r_m - b_r) from p_now, with the gyro's white
  /// noise at the buffered AHRS rate and the extrapolation variances, into out.covariance.
  void output_covariance(const NavImuRing& imu, const NavStateMat& p_now,
                         double r_extrapolation_var, const Eigen::Vector3d& v_extrapolation_var,
                         NavOutput& out) const;
  TimeNs period_ns() const { return period_ns_; }

 private:
  TimeNs period_ns_ = 0;
  TimeNs imu_timeout_ns_ = 0;
  double gyro_noise_rad_s_rt_hz_ = 0.0;
};

/// The output blend of the position fixes' x, y corrections: the output is the state minus the
/// offset c, and c decays as a critically damped system with time constant fix_blend_time_s
/// (exactly, whatever the step). A time constant of 0 passes every correction at once.
class NavFixBlend {
 public:
  explicit NavFixBlend(double blend_time_s = 0.0) : blend_time_s_(blend_time_s) {}
  /// The blend's clock starts at t_ns (the filter's initialisation).
  void start(TimeNs t_ns) { t_ns_ = t_ns; }
  /// A fix moved the state's x, y by correction_m: the output follows it through the blend.
  void add(const Eigen::Vector2d& correction_m);
  /// The blend decayed to now_ns (nothing when now_ns is not after the last time).
  void advance(TimeNs now_ns);
  /// Subtracts the offset from out's x, y, adds c c' to their covariance, sets out.fix_blend_m.
  void apply(NavOutput& out) const;
  const Eigen::Vector2d& offset_m() const { return offset_m_; }

 private:
  double blend_time_s_ = 0.0;
  Eigen::Vector2d offset_m_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d rate_m_s_ = Eigen::Vector2d::Zero();
  TimeNs t_ns_ = 0;
};

}  // namespace auv::firmware
