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
//
// NavFilter is the façade the vehicle core uses: it admits the samples into its rings
// (control::TimestampedRing), runs the horizon, the innovation monitor (gates, step and drift
// tests), initialisation and health. The arithmetic is in units tested on their own: the
// prediction (nav_prediction.hpp), each aid's measurement model and the shared Kalman update
// (nav_fusion.hpp) and the output predictor with the fix blend (nav_output_predictor.hpp); the
// shared types are in nav_types.hpp (docs/firmware.md, "The navigation filter").
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "auv/control/timestamped_ring.hpp"
#include "auv/firmware/estimation/nav_fusion.hpp"
#include "auv/firmware/estimation/nav_output_predictor.hpp"
#include "auv/firmware/estimation/nav_prediction.hpp"
#include "auv/firmware/estimation/nav_types.hpp"

namespace auv::firmware {

/// Empty when the config is usable with the control period `period_s`; else the offending key.
std::string_view nav_config_error(const NavFilterConfig& cfg, double period_s);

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
  /// Takes back the last on_accel sample if it was taken at t_ns and is still the newest IMU
  /// instant (SensorFrontEnd::withdraw_last_motion): an instant it created is removed, one it
  /// completed gets its accelerometer half back as it was. One level. False when there is
  /// nothing to take back.
  bool withdraw_accel(TimeNs t_ns);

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
  /// nav_dvl_window_offset (nav_fusion.hpp) from the horizon state and the buffered inputs, with
  /// w = dvl_window_ms: what a window-averaged DVL sample at t_ns differs from the point velocity
  /// by. Zero when dvl_window_ms = 0. Public for the tests.
  Eigen::Vector3d dvl_window_offset(TimeNs t_ns) const;
  /// Back to the state before the first sample; the counters are kept.
  void reset();
  /// A filter built anew (a new time base) takes over the previous one's counters.
  void carry_counters(const NavCounters& c) { counters_ = c; }

 private:
  /// An aid's pending samples: a ring of (time, value) in increasing time, and the time of the
  /// newest one ever admitted (the order check outlives the ring's entries).
  using MeasRing = control::TimestampedRing<Eigen::Vector3d, kNavMeasCapacity>;
  using Meas = MeasRing::Entry;
  struct MeasQueue {
    MeasRing ring;
    TimeNs last_t_ns = 0;
    bool any = false;
    TimeNs before_last_t_ns = 0;  ///< last_t_ns before the newest push (withdraw)
    bool before_any = false;
  };

  bool push_meas(NavAid aid, TimeNs t_ns, const Eigen::Vector3d& z, TimeNs now_ns, bool finite);
  bool admit_imu(TimeNs t_ns, TimeNs now_ns, bool finite);
  /// The sample a gyro (gyro = true) or acceleration sample at t_ns goes into: the newest one
  /// when it is the same instant and lacks that half, else a new one holding the newest's values;
  /// a gyro sample behind an accelerometer-only instant of the last on_accel goes in just before
  /// it; nullptr (counted) when refused.
  NavImuSample* imu_slot(TimeNs t_ns, TimeNs now_ns, bool finite, bool gyro);
  /// The whole filter back to uninitialised, the counters kept (numeric_resets counted).
  void fault_reset();
  /// The drift test on one fused aid's innovation (y, diag S); true when it raised the alarm.
  template <int N>
  bool drift_test(NavAid aid, const Eigen::Matrix<double, N, 1>& y,
                  const Eigen::Matrix<double, N, N>& s);
  void mark_inconsistent(NavAid aid, bool drift);
  /// The horizon state and covariance predicted to t_ns (nothing when it is not later).
  void predict_horizon_to(TimeNs t_ns);
  /// The fusion horizon up to `target`: every queued measurement at or before it, oldest first
  /// over all aids (heading decimated), each after the prediction to its time; then the
  /// prediction to `target`.
  void fuse_to(TimeNs target);
  /// One sample of an aid fused into the horizon state at its time (nav_fusion.hpp's model),
  /// with the bookkeeping of the step test.
  void fuse(NavAid aid, const Meas& m);
  /// The aid's model fused (nav_fusion.hpp), true when accepted.
  bool fuse_model(NavAid aid, const Meas& m);
  /// The step test's timer after one sample: reset by an accepted one, else marks the aid after
  /// gate_reset_ms of rejections.
  void track_rejections(NavAid aid, TimeNs t_ns, bool accepted);
  /// The gate, the gross and drift tests and the update of one measurement (nav_innovation,
  /// nav_kalman_update). soft: above the gate the measurement is still fused, with its
  /// innovation covariance scaled by NIS / gate (the update shrinks as the innovation grows: a
  /// gross outlier moves nothing), counted in soft_gated; it still returns false (the reset timer
  /// runs).
  template <int N>
  bool update(const NavMeasurement<N>& m, NavAid aid, bool soft = false);
  /// The gross-error part of the step test on one sample's NIS; true when it marked the aid.
  bool gross_test(NavAid aid, double nis, double gate);
  bool try_initialise(TimeNs target_ns);
  /// Each aid's newest sample at or before target_ns (nullptr: none).
  std::array<const Meas*, kNavAidCount> latest_at_or_before(TimeNs target_ns) const;
  /// The state and covariance from the first samples (a fix or, without one, x, y = 0 with a
  /// DVL sample; depth; heading) at the horizon target_ns.
  void initialise_from(TimeNs target_ns, const Meas* pos, const Meas* depth, const Meas* heading,
                       const Meas* dvl);
  void drop_older_than(TimeNs t_ns);
  NavHealth health(TimeNs now_ns, const NavOutput& out) const;

  NavFilterConfig cfg_;
  double period_s_ = 0.05;
  TimeNs delay_ns_ = 0;
  TimeNs imu_timeout_ns_ = 0;
  NavPrediction prediction_;
  NavOutputPredictor output_;

  NavImuRing imu_{};
  TimeNs last_accel_ns_ = 0;
  bool any_accel_ = false;
  /// What the last accepted on_accel changed (withdraw_accel).
  struct AccelUndo {
    bool armed = false;
    bool created = false;  ///< it pushed a new instant
    TimeNs t_ns = 0;
    NavImuSample before{};  ///< the instant before it (when it completed one)
    TimeNs last_accel_ns = 0;
    bool any_accel = false;
  };
  AccelUndo accel_undo_{};
  /// The newest IMU instant is the last on_accel's own, with no gyro half (imu_slot).
  bool accel_only_newest() const;

  std::array<MeasQueue, kNavAidCount> meas_{};
  std::array<TimeNs, kNavAidCount> last_accept_ns_{};
  std::array<TimeNs, kNavAidCount> first_reject_ns_{};
  std::array<bool, kNavAidCount> rejecting_{};
  TimeNs last_heading_fused_ns_ = 0;
  bool heading_fused_ = false;
  TimeNs last_dvl_fused_ns_ = 0;
  bool dvl_fused_ = false;
  TimeNs last_fix_fused_ns_ = 0;
  bool fix_fused_ = false;
  NavFixBlend blend_;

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
