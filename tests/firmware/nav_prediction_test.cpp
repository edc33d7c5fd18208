// NavPrediction: the navigation filter's IMU integration on its own (a hand-built input ring, no
// filter): exact kinematics where the model is exact, the covariance finite and PSD over any
// interval, the process noise where nothing else moves it.
#include "auv/firmware/estimation/nav_prediction.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <numbers>

namespace auv::firmware {
namespace {

constexpr TimeNs kMs = 1'000'000;
constexpr TimeNs kS = 1'000'000'000;

/// n AHRS instants every dt_ns from t0_ns, each with yaw rate r and (when accel_fresh) the
/// acceleration a measured at its own time.
NavImuRing ring_of(TimeNs t0_ns, TimeNs dt_ns, int n, double r_rad_s, const Eigen::Vector3d& a,
                   bool with_accel = true) {
  NavImuRing ring;
  for (int k = 0; k < n; ++k) {
    const TimeNs t = t0_ns + k * dt_ns;
    NavImuSample s;
    s.r_rad_s = r_rad_s;
    s.has_gyro = true;
    if (with_accel) {
      s.accel = a;
      s.accel_t_ns = t;
      s.has_accel = true;
      s.any_accel = true;
    }
    ring.push(t, s);
  }
  return ring;
}

NavStateVec moving(double u, double v, double psi) {
  NavStateVec s = NavStateVec::Zero();
  s(kNavU) = u;
  s(kNavV) = v;
  s(kNavPsi) = psi;
  return s;
}

TEST(NavPrediction, ConstantVelocityIsCarriedAlongTheHeadingExactly) {
  const NavPrediction pred{NavFilterConfig{}};
  const NavImuRing imu = ring_of(0, 10 * kMs, 101, 0.0, Eigen::Vector3d::Zero());
  NavStateVec s = moving(1.0, 0.5, std::numbers::pi / 2.0);  // body x along north-east's y
  pred.propagate_mean(imu, s, 0, kS);
  EXPECT_NEAR(s(kNavX), -0.5, 1e-12);
  EXPECT_NEAR(s(kNavY), 1.0, 1e-12);
  EXPECT_NEAR(s(kNavU), 1.0, 1e-15);
  EXPECT_NEAR(s(kNavV), 0.5, 1e-15);
}

TEST(NavPrediction, ConstantAccelerationGivesTheKinematicVelocityAndPosition) {
  const NavPrediction pred{NavFilterConfig{}};
  const Eigen::Vector3d a(0.4, -0.2, 0.1);
  const NavImuRing imu = ring_of(0, 10 * kMs, 201, 0.0, a);
  NavStateVec s = moving(1.0, 0.0, 0.0);
  pred.propagate_mean(imu, s, 0, 2 * kS);
  EXPECT_NEAR(s(kNavU), 1.0 + 0.4 * 2.0, 1e-12);
  EXPECT_NEAR(s(kNavV), -0.2 * 2.0, 1e-12);
  EXPECT_NEAR(s(kNavW), 0.1 * 2.0, 1e-12);
  EXPECT_NEAR(s(kNavX), 1.0 * 2.0 + 0.5 * 0.4 * 4.0, 1e-12);  // the midpoint rule is exact here
  EXPECT_NEAR(s(kNavY), 0.5 * -0.2 * 4.0, 1e-12);
  EXPECT_NEAR(s(kNavZ), 0.5 * 0.1 * 4.0, 1e-12);
}

TEST(NavPrediction, AccelerometerBiasIsSubtracted) {
  const NavPrediction pred{NavFilterConfig{}};
  const Eigen::Vector3d bias(0.05, -0.03, 0.02);
  const NavImuRing imu = ring_of(0, 10 * kMs, 101, 0.0, bias);
  NavStateVec s = moving(0.3, 0.0, 0.0);
  s.segment<3>(kNavBax) =
      bias;  // the sensor measures only its bias: the vehicle is not accelerating
  pred.propagate_mean(imu, s, 0, kS);
  EXPECT_NEAR(s(kNavU), 0.3, 1e-15);
  EXPECT_NEAR(s(kNavV), 0.0, 1e-15);
  EXPECT_NEAR(s(kNavX), 0.3, 1e-12);
}

TEST(NavPrediction, YawRateIsInterpolatedLinearlyAndTheGyroBiasSubtracted) {
  const NavPrediction pred{NavFilterConfig{}};
  NavImuRing imu;
  NavImuSample a;
  a.r_rad_s = 0.0;
  NavImuSample b;
  b.r_rad_s = 1.0;
  imu.push(0, a);
  imu.push(kS, b);
  EXPECT_NEAR(pred.input_at(imu, kS / 4).r_rad_s, 0.25, 1e-15);
  EXPECT_EQ(pred.input_at(imu, 2 * kS).r_rad_s, 1.0);  // held beyond the newest
  NavStateVec s = NavStateVec::Zero();
  s(kNavBr) = 0.1;
  pred.propagate_mean(imu, s, 0, kS);
  EXPECT_NEAR(s(kNavPsi), 0.5 - 0.1, 1e-12);  // the integral of the ramp, minus the bias
}

TEST(NavPrediction, AccelerationOlderThanTheTimeoutIsNotUsed) {
  NavFilterConfig cfg;
  cfg.imu_timeout_ms = 50.0;
  const NavPrediction pred{cfg};
  NavImuRing imu = ring_of(0, 10 * kMs, 1, 0.0, Eigen::Vector3d(1.0, 0.0, 0.0));
  NavImuSample gyro_only = imu.newest().value;  // holds the old acceleration
  gyro_only.has_accel = false;
  imu.push(100 * kMs, gyro_only);
  EXPECT_TRUE(pred.input_at(imu, -1).accel_fresh);         // covered by the first sample, its own
  EXPECT_FALSE(pred.input_at(imu, 60 * kMs).accel_fresh);  // covered by the second: 100 ms old
  NavStateVec s = NavStateVec::Zero();
  pred.propagate_mean(imu, s, 0, 100 * kMs);
  EXPECT_EQ(s(kNavU), 0.0);  // the segment's covering sample's acceleration is 100 ms old
}

TEST(NavPrediction, OneCovarianceStepFromZeroIsTheProcessNoise) {
  NavFilterConfig cfg;
  const NavPrediction pred{cfg};
  NavStateMat p = NavStateMat::Zero();
  NavInput fresh;
  fresh.accel_fresh = true;
  const double dt = 0.01;
  pred.propagate_cov(p, NavStateVec::Zero(), fresh, dt);
  const double qa = cfg.accel_noise_m_s2_rt_hz * cfg.accel_noise_m_s2_rt_hz;
  EXPECT_DOUBLE_EQ(p(kNavX, kNavX), cfg.position_noise_m_rt_s * cfg.position_noise_m_rt_s * dt);
  EXPECT_DOUBLE_EQ(p(kNavPsi, kNavPsi),
                   cfg.gyro_noise_rad_s_rt_hz * cfg.gyro_noise_rad_s_rt_hz * dt);
  EXPECT_DOUBLE_EQ(p(kNavW, kNavW), qa * dt);
  EXPECT_DOUBLE_EQ(p(kNavBr, kNavBr),
                   cfg.gyro_bias_noise_rad_s2_rt_hz * cfg.gyro_bias_noise_rad_s2_rt_hz * dt);
  EXPECT_EQ(p(kNavX, kNavU), 0.0);
  // Without a fresh acceleration the velocity noise is the constant-velocity model's.
  NavStateMat q = NavStateMat::Zero();
  pred.propagate_cov(q, NavStateVec::Zero(), NavInput{}, dt);
  EXPECT_DOUBLE_EQ(q(kNavW, kNavW),
                   cfg.accel_missing_noise_m_s2_rt_hz * cfg.accel_missing_noise_m_s2_rt_hz * dt);
}

TEST(NavPrediction, VelocityUncertaintyFlowsIntoPositionAlongTheHeading) {
  const NavPrediction pred{NavFilterConfig{}};
  const NavImuRing imu = ring_of(0, 10 * kMs, 101, 0.0, Eigen::Vector3d::Zero());
  NavStateMat p = NavStateMat::Identity() * 1e-12;
  p(kNavU, kNavU) = 0.01;  // 0.1 m/s along the body x, heading north
  pred.propagate_cov_through(imu, p, moving(0.0, 0.0, 0.0), 0, kS);
  EXPECT_NEAR(p(kNavX, kNavX), 0.01, 1e-4);  // 1 s later: 0.1 m along x
  EXPECT_LT(p(kNavY, kNavY), 1e-6);
  EXPECT_NEAR(p(kNavX, kNavU), 0.01, 1e-4);
}

TEST(NavPrediction, LongIntervalsStayFiniteSymmetricAndPsd) {
  const NavPrediction pred{NavFilterConfig{}};
  struct Case {
    double r_rad_s;
    TimeNs span_ns;
  };
  // 16 rad/s for 10 s and 1 rad/s for 10 minutes, both far beyond the buffered inputs (the
  // acceleration stale: the constant-velocity model's noise).
  for (const Case c : {Case{16.0, 10 * kS}, Case{1.0, 600 * kS}}) {
    const NavImuRing imu = ring_of(0, 500 * kMs, 2, c.r_rad_s, Eigen::Vector3d(0.5, -0.5, 0.1));
    NavStateMat p = NavStateMat::Identity() * 1e-4;
    NavStateVec s = moving(2.0, -1.0, 0.3);
    pred.propagate_cov_through(imu, p, s, 0, c.span_ns);
    EXPECT_TRUE(p.allFinite()) << c.r_rad_s;
    EXPECT_EQ((p - p.transpose()).norm(), 0.0) << c.r_rad_s;
    EXPECT_TRUE(nav_numerically_sound(NavStateVec::Zero(), p)) << c.r_rad_s;
    const Eigen::SelfAdjointEigenSolver<NavStateMat> eig(p);
    EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-9 * eig.eigenvalues().maxCoeff()) << c.r_rad_s;
    // Bounded growth: no exponential mode from the covariance's own transition (the u-v
    // rotation is exact), only the noise's random walk and its integral into x, y (a
    // first-order rotation at 16 rad/s grows P x257 per second).
    EXPECT_LT(eig.eigenvalues().maxCoeff(), 1e9) << c.r_rad_s;
    pred.propagate_mean(imu, s, 0, c.span_ns);
    EXPECT_TRUE(s.allFinite()) << c.r_rad_s;
  }
}

TEST(NavPrediction, NumericalSoundnessRejectsNonFiniteNegativeAndIndefinite) {
  const NavStateMat ok = NavStateMat::Identity();
  EXPECT_TRUE(nav_numerically_sound(NavStateVec::Zero(), ok));
  NavStateVec nan_state = NavStateVec::Zero();
  nan_state(kNavX) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(nav_numerically_sound(nan_state, ok));
  NavStateMat negative = ok;
  negative(kNavZ, kNavZ) = -1e-6;
  EXPECT_FALSE(nav_numerically_sound(NavStateVec::Zero(), negative));
  NavStateMat indefinite = ok;
  indefinite(kNavX, kNavY) = indefinite(kNavY, kNavX) = 1.5;  // correlation above 1
  EXPECT_FALSE(nav_numerically_sound(NavStateVec::Zero(), indefinite));
}

}  // namespace
}  // namespace auv::firmware
