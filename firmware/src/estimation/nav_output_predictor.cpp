#include "auv/firmware/estimation/nav_output_predictor.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "auv/control/kinematics.hpp"

namespace auv::firmware {
namespace {

using hal::ms_to_ns;
using hal::ns_to_s;

using control::wrap_pi;  // (-pi, pi], the project's one convention

}  // namespace

NavOutputPredictor::NavOutputPredictor(const NavFilterConfig& cfg, double period_s)
    : period_ns_(static_cast<TimeNs>(std::llround(period_s * 1e9))),
      imu_timeout_ns_(ms_to_ns(cfg.imu_timeout_ms)),
      gyro_noise_rad_s_rt_hz_(cfg.gyro_noise_rad_s_rt_hz) {}

bool NavOutputPredictor::predict(const NavPrediction& prediction, const NavImuRing& imu,
                                 const NavStateVec& s_h, const NavStateMat& p_h, TimeNs t_h_ns,
                                 TimeNs now_ns, NavOutput& out) const {
  // The mean d xi2/dt over the period ending now comes from the same propagation (no fusion
  // jump inside it): the state at the period's start, then on to now.
  const TimeNs t_prev = std::max(now_ns - period_ns_, t_h_ns);
  NavStateVec s_prev = s_h;
  prediction.propagate_mean(imu, s_prev, t_h_ns, t_prev);
  const TimeNs t_settled = now_ns - 2 * period_ns_;
  settle(prediction, imu, s_h, t_h_ns, now_ns, t_prev, t_settled, out);
  NavStateVec s_now = s_prev;
  prediction.propagate_mean(imu, s_now, t_prev, now_ns);
  NavStateMat p_now = p_h;
  prediction.propagate_cov_through(imu, p_now, s_h, t_h_ns, now_ns);
  if (!nav_numerically_sound(s_now, p_now)) {
    return false;
  }

  const NavInput u_now = prediction.input_at(imu, now_ns);
  control::StateEstimate& e = out.estimate;
  e.pose << s_now(kNavX), s_now(kNavY), s_now(kNavZ), wrap_pi(s_now(kNavPsi));
  e.body_vel << s_now(kNavU), s_now(kNavV), s_now(kNavW), u_now.r_rad_s - s_now(kNavBr);

  if (now_ns > t_prev) {
    const double span_s = ns_to_s(now_ns - t_prev);
    const NavInput u_prev = prediction.input_at(imu, t_prev);
    e.body_acc.head<3>() = (s_now.segment<3>(kNavU) - s_prev.segment<3>(kNavU)) / span_s;
    e.body_acc(3) = (u_now.r_rad_s - u_prev.r_rad_s) / span_s;
    e.has_body_acc = e.body_acc.allFinite();
  }
  // The newest AHRS sample is up to one AHRS period plus its latency old. The yaw rate is
  // carried to now with the period's mean yaw acceleration; the acceleration is held from the
  // newest sample. Both extrapolations are uncertain by about the change they could miss: a
  // third of the yaw-rate step's square, and for u, v, w the newest sample-to-sample change of
  // the acceleration times the age, squared, over three (a slower AHRS extrapolates further:
  // measured NEES in bounds on 65 % of steps at 50 Hz without this term).
  double r_extrapolation_var = 0.0;
  Eigen::Vector3d v_extrapolation_var = Eigen::Vector3d::Zero();
  extrapolate_ahrs(imu, now_ns, e, r_extrapolation_var, v_extrapolation_var);
  output_covariance(imu, p_now, r_extrapolation_var, v_extrapolation_var, out);
  out.velocity_sigma_m_s =
      std::sqrt(p_now(kNavU, kNavU) + p_now(kNavV, kNavV) + p_now(kNavW, kNavW));
  return true;
}

void NavOutputPredictor::settle(const NavPrediction& prediction, const NavImuRing& imu,
                                const NavStateVec& s_h, TimeNs t_h_ns, TimeNs now_ns, TimeNs t_prev,
                                TimeNs t_settled, NavOutput& out) const {
  if (!imu.empty() && t_settled >= t_h_ns && t_prev == now_ns - period_ns_ &&
      imu.newest().t_ns >= t_prev) {
    // The period before last, fully measured: its start, then on to its end (= t_prev).
    NavStateVec s_start = s_h;
    prediction.propagate_mean(imu, s_start, t_h_ns, t_settled);
    NavStateVec s_end = s_start;
    prediction.propagate_mean(imu, s_end, t_settled, t_prev);
    const NavInput u_start = prediction.input_at(imu, t_settled);
    const NavInput u_end = prediction.input_at(imu, t_prev);
    const double span_s = ns_to_s(t_prev - t_settled);
    out.settled_body_acc.head<3>() = (s_end.segment<3>(kNavU) - s_start.segment<3>(kNavU)) / span_s;
    out.settled_body_acc(3) = (u_end.r_rad_s - u_start.r_rad_s) / span_s;
    out.settled_body_vel << s_end.segment<3>(kNavU), u_end.r_rad_s - s_end(kNavBr);
    out.has_settled_acc = out.settled_body_acc.allFinite() && out.settled_body_vel.allFinite();
  }
}

void NavOutputPredictor::extrapolate_ahrs(const NavImuRing& imu, TimeNs now_ns,
                                          control::StateEstimate& e, double& r_extrapolation_var,
                                          Eigen::Vector3d& v_extrapolation_var) const {
  if (!imu.empty() && e.has_body_acc) {
    const NavImuRing::Entry& newest = imu.newest();
    const double age_s = std::clamp(ns_to_s(now_ns - newest.t_ns), 0.0, ns_to_s(imu_timeout_ns_));
    const double step = e.body_acc(3) * age_s;
    e.body_vel(3) += step;
    r_extrapolation_var = step * step / 3.0;
    if (imu.size() >= 2) {
      const NavImuSample& before = imu.from_newest(1).value;
      const Eigen::Vector3d dv = (newest.value.accel - before.accel) * age_s;
      v_extrapolation_var = dv.cwiseAbs2() / 3.0;
    }
  }
}

void NavOutputPredictor::output_covariance(const NavImuRing& imu, const NavStateMat& p_now,
                                           double r_extrapolation_var,
                                           const Eigen::Vector3d& v_extrapolation_var,
                                           NavOutput& out) const {
  // Covariance of [x y z psi u v w r], with r = r_m - b_r.
  out.covariance.topLeftCorner<7, 7>() = p_now.topLeftCorner<7, 7>();
  out.covariance.block<7, 1>(0, 7) = -p_now.block<7, 1>(0, kNavBr);
  out.covariance.block<1, 7>(7, 0) = -p_now.block<1, 7>(kNavBr, 0);
  double gyro_var = 0.0;
  if (imu.size() >= 2) {
    const TimeNs span = imu.newest().t_ns - imu.oldest().t_ns;
    const double rate_hz = static_cast<double>(imu.size() - 1) / std::max(ns_to_s(span), 1e-6);
    gyro_var = gyro_noise_rad_s_rt_hz_ * gyro_noise_rad_s_rt_hz_ * rate_hz;
  }
  out.covariance(7, 7) = p_now(kNavBr, kNavBr) + gyro_var + r_extrapolation_var;
  for (Eigen::Index i = 0; i < 3; ++i) {
    out.covariance(4 + i, 4 + i) += v_extrapolation_var(i);
  }
}

void NavFixBlend::add(const Eigen::Vector2d& correction_m) {
  if (blend_time_s_ > 0.0) {
    offset_m_ += correction_m;
  }
}

void NavFixBlend::advance(TimeNs now_ns) {
  if (now_ns <= t_ns_) {
    return;
  }
  const double dt_s = ns_to_s(now_ns - t_ns_);
  t_ns_ = now_ns;
  if (!(blend_time_s_ > 0.0)) {
    offset_m_.setZero();
    rate_m_s_.setZero();
    return;
  }
  // Exact critically damped decay, w = 1 / fix_blend_time_s: from (c0, c0') after t,
  //   c = (c0 + (c0' + w c0) t) e^-wt,   c' = (c0' - w (c0' + w c0) t) e^-wt.
  const double w = 1.0 / blend_time_s_;
  const double e = std::exp(-w * dt_s);
  const Eigen::Vector2d a = rate_m_s_ + w * offset_m_;
  offset_m_ = (offset_m_ + a * dt_s) * e;
  rate_m_s_ = (rate_m_s_ - w * a * dt_s) * e;
  if (offset_m_.norm() < 1e-9 && rate_m_s_.norm() < 1e-9) {
    offset_m_.setZero();
    rate_m_s_.setZero();
  }
}

void NavFixBlend::apply(NavOutput& out) const {
  out.estimate.pose(control::kDofX) -= offset_m_.x();
  out.estimate.pose(control::kDofY) -= offset_m_.y();
  out.covariance.topLeftCorner<2, 2>() += offset_m_ * offset_m_.transpose();
  out.fix_blend_m = offset_m_;
}

}  // namespace auv::firmware
