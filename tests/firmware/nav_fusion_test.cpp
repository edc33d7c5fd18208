// The navigation filter's fusions on their own: the shared Kalman update (nav_innovation,
// nav_kalman_update) and each aid's measurement model (DVL velocity with its window offset,
// position fix, depth, heading), fused into a hand-made state and covariance.
#include "auv/firmware/estimation/nav_fusion.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>

namespace auv::firmware {
namespace {

constexpr TimeNs kMs = 1'000'000;

/// A state with every component set and a covariance with correlations (x-u, y-v, z-w, psi-b_r).
NavStateVec some_state() {
  NavStateVec s;
  s << 1.0, -2.0, 3.0, 0.4, 0.5, -0.6, 0.1, 0.01, -0.02, 0.005, 0.001;
  return s;
}
NavStateMat some_covariance() {
  NavStateMat p = NavStateMat::Identity() * 1e-3;
  p(kNavX, kNavX) = p(kNavY, kNavY) = 4e-4;
  p(kNavX, kNavU) = p(kNavU, kNavX) = 1e-4;
  p(kNavY, kNavV) = p(kNavV, kNavY) = -1e-4;
  p(kNavZ, kNavW) = p(kNavW, kNavZ) = 2e-4;
  p(kNavPsi, kNavBr) = p(kNavBr, kNavPsi) = -2e-4;
  return p;
}

template <int N>
void fuse(NavStateVec& s, NavStateMat& p, const NavMeasurement<N>& m, double scale = 1.0) {
  nav_kalman_update<N>(s, p, m, nav_innovation<N>(p, m), scale);
}

bool psd(const NavStateMat& p) {
  const Eigen::SelfAdjointEigenSolver<NavStateMat> eig(p);
  return p.allFinite() && (p - p.transpose()).norm() == 0.0 && eig.eigenvalues().minCoeff() > 0.0;
}

// --- the shared update ---

TEST(NavKalmanUpdate, ScalarUpdateGivesTheOptimalVarianceAndCorrection) {
  NavStateVec s = NavStateVec::Zero();
  NavStateMat p = NavStateMat::Identity();
  p(kNavZ, kNavZ) = 4.0;
  const NavMeasurement<1> m = nav_depth_measurement(s, 1.0, 1.0);  // R = 1, y = 1
  const NavInnovation<1> inn = nav_innovation<1>(p, m);
  EXPECT_DOUBLE_EQ(inn.s(0, 0), 5.0);
  EXPECT_DOUBLE_EQ(inn.nis, 1.0 / 5.0);
  nav_kalman_update<1>(s, p, m, inn, 1.0);
  EXPECT_NEAR(s(kNavZ), 4.0 / 5.0, 1e-15);
  EXPECT_NEAR(p(kNavZ, kNavZ), 4.0 / 5.0, 1e-15);  // P R / (P + R)
}

TEST(NavKalmanUpdate, ShrunkGainMovesLessAndStaysPsd) {
  NavStateVec full = some_state();
  NavStateMat p_full = some_covariance();
  NavStateVec soft = full;
  NavStateMat p_soft = p_full;
  const NavMeasurement<2> m = nav_position_measurement(full, 1.2, -1.9, 0.02);
  fuse<2>(full, p_full, m);
  fuse<2>(soft, p_soft, m, 0.25);
  EXPECT_NEAR(soft(kNavX) - 1.0, 0.25 * (full(kNavX) - 1.0), 1e-15);
  EXPECT_TRUE(psd(p_soft));
  // Less information than the optimal gain: more variance left.
  EXPECT_GT(p_soft(kNavX, kNavX), p_full(kNavX, kNavX));
  EXPECT_LT(p_soft(kNavX, kNavX), some_covariance()(kNavX, kNavX));
}

// --- each aid's model ---

TEST(NavDvlFusion, ZeroInnovationLeavesTheState) {
  const NavStateVec s0 = some_state();
  NavStateVec s = s0;
  NavStateMat p = some_covariance();
  const Eigen::Vector3d offset(0.01, -0.02, 0.0);
  const Eigen::Vector3d z = s0.segment<3>(kNavU) + offset;  // the window-averaged prediction
  const NavMeasurement<3> m = nav_dvl_measurement(s, z, offset, 0.003);
  EXPECT_EQ(m.y.norm(), 0.0);
  fuse<3>(s, p, m);
  EXPECT_EQ((s - s0).norm(), 0.0);
}

TEST(NavDvlFusion, ReducesTheVelocityVarianceAndCorrectsThePositionThroughItsCorrelation) {
  NavStateVec s = some_state();
  NavStateMat p = some_covariance();
  const NavStateMat p0 = p;
  fuse<3>(s, p,
          nav_dvl_measurement(s, Eigen::Vector3d(0.6, -0.6, 0.1), Eigen::Vector3d::Zero(), 0.003));
  for (const Eigen::Index i : {kNavU, kNavV, kNavW}) {
    EXPECT_LT(p(i, i), 0.01 * p0(i, i)) << i;  // 3 mm/s against 3 cm/s
  }
  EXPECT_GT(s(kNavU), 0.59);
  EXPECT_GT(s(kNavX), 1.0);  // x and u are correlated: the x estimate moves with u's correction
  EXPECT_LT(p(kNavX, kNavX), p0(kNavX, kNavX));
  EXPECT_EQ(p(kNavPsi, kNavPsi), p0(kNavPsi, kNavPsi));  // uncorrelated: untouched
  EXPECT_TRUE(psd(p));
}

TEST(NavDvlFusion, WindowOffsetOfAnAccelerationStepIsAnEighthOfItTimesTheWindow) {
  // Acceleration 0 up to t = 1 s, then 1 m/s^2 along x (each sample is the mean over the 10 ms
  // before it): over a 100 ms window centred on the step the mean velocity is ahead of v(1 s)
  // by a w / 8 (the second half's mean of a tau).
  NavFilterConfig cfg;
  const NavPrediction pred{cfg};
  NavImuRing imu;
  for (TimeNs k = 0; k <= 200; ++k) {
    NavImuSample smp;
    smp.accel = Eigen::Vector3d(k > 100 ? 1.0 : 0.0, 0.0, 0.0);
    smp.accel_t_ns = k * 10 * kMs;
    smp.any_accel = smp.has_accel = smp.has_gyro = true;
    imu.push(k * 10 * kMs, smp);
  }
  const NavStateVec s = NavStateVec::Zero();
  const Eigen::Vector3d off = nav_dvl_window_offset(pred, imu, s, 1000 * kMs, 100.0);
  EXPECT_NEAR(off.x(), 0.1 / 8.0, 1e-12);
  EXPECT_NEAR(off.y(), 0.0, 1e-15);
  // A constant acceleration changes v symmetrically about t: no offset. No window: none.
  EXPECT_NEAR(nav_dvl_window_offset(pred, imu, s, 1500 * kMs, 100.0).norm(), 0.0, 1e-12);
  EXPECT_EQ(nav_dvl_window_offset(pred, imu, s, 1000 * kMs, 0.0), Eigen::Vector3d::Zero());
}

TEST(NavPositionFusion, ZeroInnovationLeavesTheStateAndTheFixReducesXyVariance) {
  const NavStateVec s0 = some_state();
  NavStateVec s = s0;
  NavStateMat p = some_covariance();
  const NavStateMat p0 = p;
  fuse<2>(s, p, nav_position_measurement(s, s0(kNavX), s0(kNavY), 0.02));
  EXPECT_EQ((s - s0).norm(), 0.0);
  EXPECT_LT(p(kNavX, kNavX), p0(kNavX, kNavX));
  EXPECT_LT(p(kNavY, kNavY), p0(kNavY, kNavY));
  EXPECT_EQ(p(kNavZ, kNavZ), p0(kNavZ, kNavZ));
  EXPECT_TRUE(psd(p));
}

TEST(NavPositionFusion, PullsXyTowardTheFixByTheGain) {
  NavStateVec s = some_state();
  NavStateMat p = some_covariance();
  // P = 4e-4, R = 4e-4: the state moves half way (x and y each; their cross terms are zero).
  fuse<2>(s, p, nav_position_measurement(s, 1.1, -2.2, 0.02));
  EXPECT_NEAR(s(kNavX), 1.05, 1e-12);
  EXPECT_NEAR(s(kNavY), -2.1, 1e-12);
}

TEST(NavDepthFusion, ZeroInnovationLeavesTheStateAndDepthReducesOnlyCorrelatedVariances) {
  const NavStateVec s0 = some_state();
  NavStateVec s = s0;
  NavStateMat p = some_covariance();
  const NavStateMat p0 = p;
  fuse<1>(s, p, nav_depth_measurement(s, s0(kNavZ), 0.005));
  EXPECT_EQ((s - s0).norm(), 0.0);
  EXPECT_LT(p(kNavZ, kNavZ), 0.05 * p0(kNavZ, kNavZ));
  EXPECT_LT(p(kNavW, kNavW), p0(kNavW, kNavW));  // w correlates with z
  EXPECT_EQ(p(kNavX, kNavX), p0(kNavX, kNavX));
  EXPECT_TRUE(psd(p));
}

TEST(NavHeadingFusion, InnovationAcrossPiIsTheShortWayAndTheResultWrapped) {
  NavStateVec s = NavStateVec::Zero();
  s(kNavPsi) = 3.1;
  NavStateMat p = NavStateMat::Identity() * 1e-2;
  const NavMeasurement<1> m = nav_heading_measurement(s, -3.1, 0.003);
  EXPECT_NEAR(m.y(0), 2.0 * std::numbers::pi - 6.2, 1e-12);  // +0.083 rad, not -6.2
  fuse<1>(s, p, m);
  EXPECT_LE(s(kNavPsi), std::numbers::pi);
  EXPECT_GT(s(kNavPsi), -std::numbers::pi);
  EXPECT_NEAR(std::remainder(s(kNavPsi) - -3.1, 2.0 * std::numbers::pi), 0.0, 1e-3);
  EXPECT_LT(p(kNavPsi, kNavPsi), 1e-3 * 1e-2);
}

TEST(NavHeadingFusion, ZeroInnovationLeavesTheStateAndCorrectsTheCorrelatedGyroBiasVariance) {
  const NavStateVec s0 = some_state();
  NavStateVec s = s0;
  NavStateMat p = some_covariance();
  const NavStateMat p0 = p;
  fuse<1>(s, p, nav_heading_measurement(s, s0(kNavPsi), 0.003));
  EXPECT_EQ((s - s0).norm(), 0.0);
  EXPECT_LT(p(kNavPsi, kNavPsi), 0.01 * p0(kNavPsi, kNavPsi));
  EXPECT_LT(p(kNavBr, kNavBr), p0(kNavBr, kNavBr));
  EXPECT_TRUE(psd(p));
}

}  // namespace
}  // namespace auv::firmware
