#include "auv/vehicle/allocation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

using auv::control::Vec4;
using auv::vehicle::AllocationConfig;
using auv::vehicle::AllocationError;
using auv::vehicle::cyclops_default_allocation;
using auv::vehicle::SaturationStrategy;
using auv::vehicle::ThrustAllocator;

constexpr double kBigThrust = 1e6;

// B * P must be the 4x4 identity: every generalized force is reproduced exactly below saturation.
TEST(ThrustAllocation, DefaultLayoutRightInverseIsIdentity) {
  const AllocationConfig cfg = cyclops_default_allocation(300.0);
  ASSERT_EQ(validate(cfg), AllocationError::kOk);
  const ThrustAllocator alloc(cfg);
  const Eigen::Matrix4d bp = alloc.matrix() * alloc.pseudo_inverse();
  EXPECT_TRUE(bp.isApprox(Eigen::Matrix4d::Identity(), 1e-12)) << bp;
}

// Pure surge is carried by the two surge thrusters only, equally.
TEST(ThrustAllocation, PureSurgeUsesOnlySurgeThrusters) {
  const ThrustAllocator alloc(cyclops_default_allocation(kBigThrust));
  const auto r = alloc.allocate(Vec4(100.0, 0.0, 0.0, 0.0));
  ASSERT_TRUE(r.valid);
  for (Eigen::Index i = 0; i < 8; ++i) {
    const bool surge = i == 2 || i == 3;
    EXPECT_NEAR(r.thrust_n(i), surge ? 50.0 : 0.0, 1e-9) << "thruster " << i;
  }
  EXPECT_TRUE(r.achieved.isApprox(Vec4(100.0, 0.0, 0.0, 0.0), 1e-12));
}

// Pure yaw: no net surge, sway or heave; the lateral pairs push in opposite senses fore and aft,
// and a positive (clockwise from above) moment pushes the fore pair to starboard.
TEST(ThrustAllocation, PureYawGivesOpposedLateralPairsAndNoHeave) {
  const ThrustAllocator alloc(cyclops_default_allocation(kBigThrust));
  const auto r = alloc.allocate(Vec4(0.0, 0.0, 0.0, 50.0));
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.thrust_n(0), 0.0, 1e-9);
  EXPECT_NEAR(r.thrust_n(1), 0.0, 1e-9);
  EXPECT_GT(r.thrust_n(4), 0.0);
  EXPECT_GT(r.thrust_n(5), 0.0);
  EXPECT_LT(r.thrust_n(6), 0.0);
  EXPECT_LT(r.thrust_n(7), 0.0);
  EXPECT_NEAR(r.thrust_n(4), -r.thrust_n(6), 1e-9);
  // The surge pair also helps (differential thrust), port forward, starboard aft.
  EXPECT_GT(r.thrust_n(2), 0.0);
  EXPECT_NEAR(r.thrust_n(2), -r.thrust_n(3), 1e-9);
  EXPECT_TRUE(r.achieved.isApprox(Vec4(0.0, 0.0, 0.0, 50.0), 1e-12));
}

// Pure heave is carried by the two vertical thrusters only.
TEST(ThrustAllocation, PureHeaveUsesOnlyVerticalThrusters) {
  const ThrustAllocator alloc(cyclops_default_allocation(kBigThrust));
  const auto r = alloc.allocate(Vec4(0.0, 0.0, 80.0, 0.0));
  EXPECT_NEAR(r.thrust_n(0), 40.0, 1e-9);
  EXPECT_NEAR(r.thrust_n(1), 40.0, 1e-9);
  for (Eigen::Index i = 2; i < 8; ++i) {
    EXPECT_NEAR(r.thrust_n(i), 0.0, 1e-9) << "thruster " << i;
  }
}

// Scale strategy: over the limit, every thrust is shortened by one factor, the most loaded
// thruster sits exactly at its limit, the achieved force is parallel to the request, and
// saturation is reported.
TEST(ThrustAllocation, ScaleSaturationKeepsDirectionAndReportsIt) {
  AllocationConfig cfg = cyclops_default_allocation(100.0);
  cfg.saturation = SaturationStrategy::kScale;
  const ThrustAllocator alloc(cfg);
  const Vec4 req(400.0, 100.0, 50.0, 20.0);
  const auto r = alloc.allocate(req);
  ASSERT_TRUE(r.valid);
  EXPECT_NE(r.saturated_mask, 0);
  EXPECT_LT(r.scale, 1.0);
  EXPECT_NEAR(r.thrust_n.cwiseAbs().maxCoeff(), 100.0, 1e-9);
  EXPECT_TRUE(r.achieved.isApprox(r.scale * req, 1e-12));
}

// Clip strategy: an axis served by unsaturated thrusters (heave here) keeps its full value while
// the saturated surge is cut to the thrusters' capacity.
TEST(ThrustAllocation, ClipSaturationKeepsUnsaturatedAxes) {
  AllocationConfig cfg = cyclops_default_allocation(100.0);
  cfg.saturation = SaturationStrategy::kClip;
  const ThrustAllocator alloc(cfg);
  const auto r = alloc.allocate(Vec4(400.0, 0.0, 50.0, 0.0));
  EXPECT_EQ(r.saturated_mask, (1U << 2) | (1U << 3));
  EXPECT_NEAR(r.achieved(0), 200.0, 1e-9);
  EXPECT_NEAR(r.achieved(2), 50.0, 1e-9);
  EXPECT_LE(r.thrust_n.cwiseAbs().maxCoeff(), 100.0);
}

// The Cyclops thrusters form two independent axis groups: heave (thrusters 0-1) and the
// horizontal F_u, F_v, T_r (2-7, coupled through yaw).
TEST(ThrustAllocation, CyclopsLayoutHasAHeaveAndAHorizontalGroup) {
  const ThrustAllocator alloc(cyclops_default_allocation(100.0));
  ASSERT_EQ(alloc.group_count(), 2U);
  EXPECT_EQ(alloc.group_of_axis(0), 0U);
  EXPECT_EQ(alloc.group_of_axis(1), 0U);
  EXPECT_EQ(alloc.group_of_axis(3), 0U);
  EXPECT_EQ(alloc.group_of_axis(2), 1U);
  EXPECT_EQ(alloc.group_of_thruster(0), 1U);
  EXPECT_EQ(alloc.group_of_thruster(1), 1U);
  for (std::size_t i = 2; i < 8; ++i) {
    EXPECT_EQ(alloc.group_of_thruster(i), 0U) << "thruster " << i;
  }
}

// Group scale: saturated heave thrusters shorten the heave force only; the horizontal force,
// served by unsaturated thrusters, is met exactly (kScale would shorten it by the heave factor).
TEST(ThrustAllocation, GroupScaleKeepsTheUnsaturatedGroupWhole) {
  AllocationConfig cfg = cyclops_default_allocation(1000.0);
  cfg.thrusters[0].max_thrust_n = 100.0;
  cfg.thrusters[1].max_thrust_n = 100.0;
  cfg.saturation = SaturationStrategy::kGroupScale;
  const ThrustAllocator alloc(cfg);
  const Vec4 req(300.0, -200.0, 400.0, 50.0);  // heave needs 200 N per 100 N thruster
  const auto r = alloc.allocate(req);
  ASSERT_TRUE(r.valid);
  EXPECT_EQ(r.saturated_mask, (1U << 0) | (1U << 1));
  EXPECT_NEAR(r.scale, 0.5, 1e-12);
  EXPECT_TRUE(r.achieved.isApprox(Vec4(300.0, -200.0, 200.0, 50.0), 1e-12));

  cfg.saturation = SaturationStrategy::kScale;
  const auto whole = ThrustAllocator(cfg).allocate(req);
  EXPECT_TRUE(whole.achieved.isApprox(0.5 * req, 1e-12));  // the behaviour group scale avoids
}

// Group scale within a saturated group keeps that group's direction: horizontal over the limit
// is shortened by one factor, heave is met exactly.
TEST(ThrustAllocation, GroupScaleKeepsTheSaturatedGroupsDirection) {
  AllocationConfig cfg = cyclops_default_allocation(100.0);
  cfg.saturation = SaturationStrategy::kGroupScale;
  const ThrustAllocator alloc(cfg);
  const Vec4 req(400.0, 100.0, 50.0, 20.0);
  const auto r = alloc.allocate(req);
  ASSERT_TRUE(r.valid);
  EXPECT_LT(r.scale, 1.0);
  EXPECT_NEAR(r.thrust_n.segment(2, 6).cwiseAbs().maxCoeff(), 100.0, 1e-9);
  const Vec4 horizontal(req(0), req(1), 0.0, req(3));
  EXPECT_TRUE(
      Vec4(r.achieved(0), r.achieved(1), 0.0, r.achieved(3)).isApprox(r.scale * horizontal, 1e-12));
  EXPECT_NEAR(r.achieved(2), 50.0, 1e-9);
}

// A layout whose thrusters couple every axis (one tilted heave thruster) has one group, and
// group scale is then exactly kScale.
TEST(ThrustAllocation, GroupScaleOfACoupledLayoutIsScale) {
  AllocationConfig cfg = cyclops_default_allocation(100.0);
  cfg.thrusters[0].direction = {0.0, 0.6, 0.8};
  cfg.saturation = SaturationStrategy::kGroupScale;
  const ThrustAllocator grouped(cfg);
  EXPECT_EQ(grouped.group_count(), 1U);
  cfg.saturation = SaturationStrategy::kScale;
  const ThrustAllocator whole(cfg);
  const Vec4 req(400.0, 100.0, 300.0, 20.0);
  const auto a = grouped.allocate(req);
  const auto b = whole.allocate(req);
  EXPECT_LT(b.scale, 1.0);
  EXPECT_EQ(a.thrust_n, b.thrust_n);
  EXPECT_DOUBLE_EQ(a.scale, b.scale);
}

// Below every limit nothing is reported saturated and the request is met exactly.
TEST(ThrustAllocation, UnsaturatedRequestIsMetExactly) {
  const ThrustAllocator alloc(cyclops_default_allocation(300.0));
  const Vec4 req(50.0, -30.0, 20.0, 10.0);
  const auto r = alloc.allocate(req);
  EXPECT_EQ(r.saturated_mask, 0);
  EXPECT_DOUBLE_EQ(r.scale, 1.0);
  EXPECT_TRUE(r.achieved.isApprox(req, 1e-12));
}

// Weighted inverse: of two heave thrusters, the one with twice the capacity takes twice the share.
TEST(ThrustAllocation, StrongerThrusterTakesProportionalShare) {
  AllocationConfig cfg = cyclops_default_allocation(100.0);
  cfg.thrusters[1].max_thrust_n = 200.0;
  const ThrustAllocator alloc(cfg);
  const auto r = alloc.allocate(Vec4(0.0, 0.0, 90.0, 0.0));
  EXPECT_NEAR(r.thrust_n(0), 30.0, 1e-9);
  EXPECT_NEAR(r.thrust_n(1), 60.0, 1e-9);
  EXPECT_TRUE(r.achieved.isApprox(Vec4(0.0, 0.0, 90.0, 0.0), 1e-12));
}

// A NaN request gives zero thrust and an invalid result, never NaN setpoints.
TEST(ThrustAllocation, NonFiniteRequestGivesZeroThrust) {
  const ThrustAllocator alloc(cyclops_default_allocation(300.0));
  const auto r = alloc.allocate(Vec4(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0, 0.0));
  EXPECT_FALSE(r.valid);
  EXPECT_TRUE(r.thrust_n.isZero());
  EXPECT_TRUE(r.achieved.isZero());
}

// Geometries that cannot produce yaw, or with bad thrusters, are refused.
TEST(ThrustAllocation, DegenerateGeometriesAreRefused) {
  AllocationConfig no_yaw;
  no_yaw.count = 3;
  no_yaw.thrusters[0] = {0.0, 0.0, {1, 0, 0}, 100.0};
  no_yaw.thrusters[1] = {0.0, 0.0, {0, 1, 0}, 100.0};
  no_yaw.thrusters[2] = {0.0, 0.0, {0, 0, 1}, 100.0};
  EXPECT_EQ(validate(no_yaw), AllocationError::kRankDeficient);

  AllocationConfig bad = cyclops_default_allocation(100.0);
  bad.thrusters[1].direction = {0.0, 0.0, 2.0};
  EXPECT_EQ(validate(bad), AllocationError::kBadThruster);
  bad = cyclops_default_allocation(100.0);
  bad.thrusters[5].max_thrust_n = 0.0;
  EXPECT_EQ(validate(bad), AllocationError::kBadThruster);
  bad.count = 0;
  EXPECT_EQ(validate(bad), AllocationError::kBadCount);
}

}  // namespace
