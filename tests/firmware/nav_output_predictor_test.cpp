// The navigation filter's output predictor on its own: a hand-made horizon state carried to the
// step time through a hand-built AHRS ring (exact for a constant-velocity and a
// constant-acceleration state), its pieces (the settled period, the AHRS extrapolation, the
// output covariance) and the fix blend.
#include "auv/firmware/estimation/nav_output_predictor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace auv::firmware {
namespace {

constexpr TimeNs kMs = 1'000'000;
constexpr double kPeriodS = 0.05;

/// AHRS instants every 10 ms in [from, to], each with yaw rate r and acceleration a.
NavImuRing ring_over(TimeNs from_ns, TimeNs to_ns, double r_rad_s, const Eigen::Vector3d& a) {
  NavImuRing ring;
  for (TimeNs t = from_ns; t <= to_ns; t += 10 * kMs) {
    NavImuSample s;
    s.r_rad_s = r_rad_s;
    s.accel = a;
    s.accel_t_ns = t;
    s.has_gyro = s.has_accel = s.any_accel = true;
    ring.push(t, s);
  }
  return ring;
}

NavStateVec horizon_state() {
  NavStateVec s = NavStateVec::Zero();
  s(kNavX) = 1.0;
  s(kNavY) = 2.0;
  s(kNavZ) = 3.0;
  s(kNavPsi) = 0.3;
  s(kNavU) = 0.5;
  s(kNavV) = -0.2;
  s(kNavW) = 0.1;
  return s;
}

struct Rig {
  NavFilterConfig cfg{};
  NavPrediction prediction{cfg};
  NavOutputPredictor predictor{cfg, kPeriodS};
  TimeNs t_h = 1000 * kMs;
  TimeNs now = 1400 * kMs;  // a 400 ms horizon
};

TEST(NavOutputPredictor, ExtrapolatesAConstantVelocityStateExactly) {
  const Rig k;
  const NavImuRing imu = ring_over(900 * kMs, 1390 * kMs, 0.0, Eigen::Vector3d::Zero());
  const NavStateVec s = horizon_state();
  NavOutput out;
  ASSERT_TRUE(
      k.predictor.predict(k.prediction, imu, s, NavStateMat::Identity() * 1e-4, k.t_h, k.now, out));
  const double c = std::cos(0.3);
  const double sn = std::sin(0.3);
  const control::StateEstimate& e = out.estimate;
  EXPECT_NEAR(e.pose(0), 1.0 + 0.4 * (c * 0.5 - sn * -0.2), 1e-12);
  EXPECT_NEAR(e.pose(1), 2.0 + 0.4 * (sn * 0.5 + c * -0.2), 1e-12);
  EXPECT_NEAR(e.pose(2), 3.0 + 0.4 * 0.1, 1e-12);
  EXPECT_NEAR(e.pose(3), 0.3, 1e-15);
  EXPECT_NEAR((e.body_vel - control::Vec4(0.5, -0.2, 0.1, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_TRUE(e.has_body_acc);
  EXPECT_NEAR(e.body_acc.norm(), 0.0, 1e-12);
  // The period before last is fully measured (a sample at 1390 ms >= now - Ts).
  EXPECT_TRUE(out.has_settled_acc);
  EXPECT_NEAR(out.settled_body_acc.norm(), 0.0, 1e-12);
  EXPECT_NEAR((out.settled_body_vel - control::Vec4(0.5, -0.2, 0.1, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_GT(out.velocity_sigma_m_s, std::sqrt(3e-4));  // grown over 400 ms
}

TEST(NavOutputPredictor, ConstantAccelerationIsTheMeanAccelerationOfBothPeriods) {
  const Rig k;
  const Eigen::Vector3d a(0.2, -0.1, 0.05);
  const NavImuRing imu = ring_over(900 * kMs, 1390 * kMs, 0.0, a);
  NavOutput out;
  ASSERT_TRUE(k.predictor.predict(k.prediction, imu, horizon_state(),
                                  NavStateMat::Identity() * 1e-4, k.t_h, k.now, out));
  EXPECT_NEAR((out.estimate.body_acc.head<3>() - a).norm(), 0.0, 1e-9);
  EXPECT_NEAR((out.settled_body_acc.head<3>() - a).norm(), 0.0, 1e-9);
  EXPECT_NEAR(out.estimate.body_vel(0), 0.5 + 0.4 * 0.2, 1e-12);
  EXPECT_NEAR(out.settled_body_vel(0), 0.5 + 0.35 * 0.2, 1e-12);  // at now - Ts
}

TEST(NavOutputPredictor, SettledPeriodNeedsAnAhrsSampleAtItsEnd) {
  const Rig k;
  // The newest sample at 1340 ms is before now - Ts = 1350 ms: the last-but-one period is
  // partly extrapolated, so nothing is settled.
  const NavImuRing imu = ring_over(900 * kMs, 1340 * kMs, 0.0, Eigen::Vector3d::Zero());
  NavOutput out;
  ASSERT_TRUE(k.predictor.predict(k.prediction, imu, horizon_state(),
                                  NavStateMat::Identity() * 1e-4, k.t_h, k.now, out));
  EXPECT_FALSE(out.has_settled_acc);
}

TEST(NavOutputPredictor, UnsoundHorizonCovarianceIsReported) {
  const Rig k;
  const NavImuRing imu = ring_over(900 * kMs, 1390 * kMs, 0.0, Eigen::Vector3d::Zero());
  NavStateMat p = NavStateMat::Identity() * 1e-4;
  p(kNavZ, kNavZ) = std::numeric_limits<double>::quiet_NaN();
  NavOutput out;
  EXPECT_FALSE(k.predictor.predict(k.prediction, imu, horizon_state(), p, k.t_h, k.now, out));
}

TEST(NavOutputPredictor, YawRateIsCarriedFromTheNewestSampleToNowWithItsVariance) {
  const Rig k;
  NavImuRing imu = ring_over(1350 * kMs, 1370 * kMs, 0.0, Eigen::Vector3d::Zero());
  imu.newest().value.accel = Eigen::Vector3d(0.1, 0.0, 0.0);  // the newest change: 0.1 m/s^2
  control::StateEstimate e;
  e.has_body_acc = true;
  e.body_acc(3) = 2.0;
  e.body_vel(3) = 0.5;
  double r_var = 0.0;
  Eigen::Vector3d v_var = Eigen::Vector3d::Zero();
  k.predictor.extrapolate_ahrs(imu, 1390 * kMs, e, r_var, v_var);  // 20 ms after the newest
  EXPECT_NEAR(e.body_vel(3), 0.5 + 2.0 * 0.02, 1e-15);
  EXPECT_NEAR(r_var, 0.04 * 0.04 / 3.0, 1e-18);
  EXPECT_NEAR(v_var.x(), (0.1 * 0.02) * (0.1 * 0.02) / 3.0, 1e-18);
  EXPECT_EQ(v_var.y(), 0.0);
}

TEST(NavOutputPredictor, ExtrapolationAgeIsClampedToTheImuTimeout) {
  const Rig k;  // imu_timeout_ms = 50
  const NavImuRing imu = ring_over(0, 0, 0.0, Eigen::Vector3d::Zero());
  control::StateEstimate e;
  e.has_body_acc = true;
  e.body_acc(3) = 2.0;
  double r_var = 0.0;
  Eigen::Vector3d v_var = Eigen::Vector3d::Zero();
  k.predictor.extrapolate_ahrs(imu, 1000 * kMs, e, r_var, v_var);
  EXPECT_NEAR(e.body_vel(3), 2.0 * 0.05, 1e-15);
  // Without a body acceleration nothing is extrapolated.
  control::StateEstimate none;
  double r_none = 0.0;
  k.predictor.extrapolate_ahrs(imu, 1000 * kMs, none, r_none, v_var);
  EXPECT_EQ(none.body_vel(3), 0.0);
  EXPECT_EQ(r_none, 0.0);
}

TEST(NavOutputPredictor, OutputCovarianceMapsTheGyroBiasOntoTheYawRate) {
  const Rig k;
  const NavImuRing imu = ring_over(0, 100 * kMs, 0.0, Eigen::Vector3d::Zero());  // 100 Hz
  NavStateMat p = NavStateMat::Identity() * 1e-4;
  p(kNavBr, kNavBr) = 2e-6;
  p(kNavPsi, kNavBr) = p(kNavBr, kNavPsi) = -1e-6;
  p(kNavX, kNavU) = p(kNavU, kNavX) = 3e-5;
  NavOutput out;
  k.predictor.output_covariance(imu, p, 1e-7, Eigen::Vector3d(1e-8, 2e-8, 3e-8), out);
  const double g = k.cfg.gyro_noise_rad_s_rt_hz;
  EXPECT_NEAR(out.covariance(7, 7), 2e-6 + g * g * 100.0 + 1e-7, 1e-18);
  EXPECT_EQ(out.covariance(3, 7), 1e-6);  // r = r_m - b_r: the sign flips
  EXPECT_EQ(out.covariance(7, 3), 1e-6);
  EXPECT_EQ(out.covariance(0, 4), 3e-5);
  EXPECT_EQ(out.covariance(4, 4), 1e-4 + 1e-8);
  EXPECT_EQ(out.covariance(6, 6), 1e-4 + 3e-8);
}

TEST(NavFixBlend, CorrectionDecaysCriticallyDampedWhateverTheStep) {
  NavFixBlend coarse(0.3);
  NavFixBlend fine(0.3);
  coarse.start(0);
  fine.start(0);
  coarse.add(Eigen::Vector2d(0.1, -0.05));
  fine.add(Eigen::Vector2d(0.1, -0.05));
  double previous = 0.1;
  for (TimeNs k = 1; k <= 30; ++k) {
    fine.advance(k * 10 * kMs);
    EXPECT_LT(fine.offset_m().x(), previous);  // monotonic, no overshoot
    EXPECT_GT(fine.offset_m().x(), 0.0);
    previous = fine.offset_m().x();
  }
  coarse.advance(300 * kMs);
  // From (c0, 0): c(t) = c0 (1 + t / T) e^(-t / T); at t = T, 2 c0 / e.
  EXPECT_NEAR(coarse.offset_m().x(), 0.2 * std::exp(-1.0), 1e-15);
  EXPECT_NEAR((coarse.offset_m() - fine.offset_m()).norm(), 0.0, 1e-15);
  coarse.advance(60'000 * kMs);
  EXPECT_EQ(coarse.offset_m(), Eigen::Vector2d::Zero());  // settled: exactly zero
}

TEST(NavFixBlend, ZeroBlendTimePassesTheCorrectionAtOnce) {
  NavFixBlend blend(0.0);
  blend.add(Eigen::Vector2d(1.0, 1.0));
  EXPECT_EQ(blend.offset_m(), Eigen::Vector2d::Zero());
}

TEST(NavFixBlend, ApplySubtractsTheOffsetAndAddsItsOuterProduct) {
  NavFixBlend blend(0.3);
  blend.add(Eigen::Vector2d(0.3, -0.4));
  NavOutput out;
  out.estimate.pose << 1.0, 2.0, 3.0, 0.1;
  out.covariance(0, 0) = out.covariance(1, 1) = 1e-4;
  blend.apply(out);
  EXPECT_DOUBLE_EQ(out.estimate.pose(0), 0.7);
  EXPECT_DOUBLE_EQ(out.estimate.pose(1), 2.4);
  EXPECT_EQ(out.estimate.pose(2), 3.0);
  EXPECT_DOUBLE_EQ(out.covariance(0, 0), 1e-4 + 0.09);
  EXPECT_DOUBLE_EQ(out.covariance(0, 1), -0.12);
  EXPECT_DOUBLE_EQ(out.covariance(1, 1), 1e-4 + 0.16);
  EXPECT_EQ(out.fix_blend_m, Eigen::Vector2d(0.3, -0.4));
}

}  // namespace
}  // namespace auv::firmware
