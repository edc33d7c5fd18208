// Reference trajectories: analytic derivatives against finite differences, the paper's spiral.
#include "auv/control/reference.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "auv/control/kinematics.hpp"

namespace auv::control {
namespace {

/// Central differences of pos and vel (yaw difference wrapped) against the analytic vel, acc.
void expect_consistent_derivatives(const TrajectoryConfig& cfg, double t_s) {
  const double h = 1e-5;
  const ReferenceSample a = sample_trajectory(cfg, t_s - h);
  const ReferenceSample b = sample_trajectory(cfg, t_s + h);
  const ReferenceSample mid = sample_trajectory(cfg, t_s);
  Vec4 dpos = (b.pos - a.pos) / (2.0 * h);
  dpos(kDofYaw) = wrap_pi(b.pos(kDofYaw) - a.pos(kDofYaw)) / (2.0 * h);
  const Vec4 dvel = (b.vel - a.vel) / (2.0 * h);
  EXPECT_LT((dpos - mid.vel).cwiseAbs().maxCoeff(), 1e-6) << "t=" << t_s;
  EXPECT_LT((dvel - mid.acc).cwiseAbs().maxCoeff(), 1e-6) << "t=" << t_s;
}

// Eq 74 with the paper's numbers: x = sin 2t, y = cos 2t - 1, z = t, heading 0 by default.
TEST(Reference, SpiralMatchesEq74) {
  const TrajectoryConfig cfg;
  for (const double t : {0.0, 0.4, 3.3, 17.0}) {
    const ReferenceSample r = sample_trajectory(cfg, t);
    EXPECT_NEAR(r.pos(kDofX), std::sin(2.0 * t), 1e-15);
    EXPECT_NEAR(r.pos(kDofY), std::cos(2.0 * t) - 1.0, 1e-15);
    EXPECT_NEAR(r.pos(kDofZ), t, 1e-15);
    EXPECT_EQ(r.pos(kDofYaw), 0.0);
    EXPECT_EQ(r.vel(kDofYaw), 0.0);
  }
}

// Spiral derivatives are exact for the constant and the tangent heading.
TEST(Reference, SpiralDerivativesMatchFiniteDifferences) {
  TrajectoryConfig cfg;
  for (const HeadingMode mode : {HeadingMode::kConstant, HeadingMode::kTangent}) {
    cfg.spiral.heading_mode = mode;
    cfg.spiral.heading_rad = 0.3;
    for (int k = 0; k < 14; ++k) {  // t = 0.05 s ... 7.98 s
      const double t = 0.05 + 0.61 * k;
      expect_consistent_derivatives(cfg, t);
    }
  }
}

// The tangent heading points along the horizontal velocity (NED yaw = atan2(dy, dx)).
TEST(Reference, TangentHeadingFollowsHorizontalVelocity) {
  TrajectoryConfig cfg;
  cfg.spiral.heading_mode = HeadingMode::kTangent;
  for (int k = 0; k < 9; ++k) {  // t = 0 s ... 5.6 s
    const double t = 0.7 * k;
    const ReferenceSample r = sample_trajectory(cfg, t);
    EXPECT_NEAR(std::cos(r.pos(kDofYaw)) * r.vel(kDofY) - std::sin(r.pos(kDofYaw)) * r.vel(kDofX),
                0.0, 1e-12);
    EXPECT_GT(std::cos(r.pos(kDofYaw)) * r.vel(kDofX) + std::sin(r.pos(kDofYaw)) * r.vel(kDofY),
              0.0);
    EXPECT_NEAR(r.vel(kDofYaw), -cfg.spiral.omega_rad_s, 1e-12);
  }
}

// Depth-yaw profile: held, ramp, held, continuous in depth, derivatives exact off the kinks.
TEST(Reference, DepthYawProfileHasKinksAndExactDerivatives) {
  TrajectoryConfig cfg;
  cfg.kind = TrajectoryKind::kDepthYaw;
  const DepthYawParams& p = cfg.depth_yaw;
  EXPECT_DOUBLE_EQ(sample_trajectory(cfg, 0.0).pos(kDofZ), p.depth_start_m);
  EXPECT_DOUBLE_EQ(sample_trajectory(cfg, p.ramp_end_s + 5.0).pos(kDofZ), p.depth_end_m);
  const double mid_s = 0.5 * (p.ramp_start_s + p.ramp_end_s);
  EXPECT_NEAR(sample_trajectory(cfg, mid_s).pos(kDofZ), 0.5 * (p.depth_start_m + p.depth_end_m),
              1e-12);
  const double eps = 1e-9;
  EXPECT_NEAR(sample_trajectory(cfg, p.ramp_start_s - eps).pos(kDofZ),
              sample_trajectory(cfg, p.ramp_start_s + eps).pos(kDofZ), 1e-6);
  EXPECT_EQ(sample_trajectory(cfg, p.ramp_start_s - eps).vel(kDofZ), 0.0);
  EXPECT_GT(sample_trajectory(cfg, p.ramp_start_s + eps).vel(kDofZ), 0.0);
  for (const double t : {1.0, p.ramp_start_s + 1.0, mid_s, p.ramp_end_s + 2.0, 70.0}) {
    expect_consistent_derivatives(cfg, t);
    EXPECT_EQ(sample_trajectory(cfg, t).pos(kDofX), 0.0);
    EXPECT_EQ(sample_trajectory(cfg, t).pos(kDofY), 0.0);
  }
}

// An unknown trajectory kind gives a non-finite sample, never a silently plausible one.
TEST(Reference, UnknownKindGivesNonFiniteSample) {
  TrajectoryConfig cfg;
  // NOLINTNEXTLINE(clang-analyzer-optin.core.EnumCastOutOfRange): the out-of-range kind is the test
  cfg.kind = static_cast<TrajectoryKind>(7);
  const ReferenceSample r = sample_trajectory(cfg, 1.0);
  EXPECT_FALSE(r.pos.allFinite());
  EXPECT_FALSE(r.vel.allFinite());
  EXPECT_FALSE(r.acc.allFinite());
}

}  // namespace
}  // namespace auv::control
