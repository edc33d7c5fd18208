// Section 5.1 disturbances: onset time, values, and how they enter the plant.
#include "auv/sim/disturbance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "auv/sim/plant.hpp"

namespace {

using auv::control::Vec4;
using auv::sim::disturbance_force;
using auv::sim::DisturbanceConfig;

DisturbanceConfig paper() {
  DisturbanceConfig d;
  d.enabled = true;
  return d;
}

// Nothing acts before t = 15 s; from 15 s on the paper's values apply.
TEST(Disturbance, StartsExactlyAtStartTime) {
  const DisturbanceConfig d = paper();
  EXPECT_EQ(disturbance_force(d, 0.0), Vec4::Zero());
  EXPECT_EQ(disturbance_force(d, std::nextafter(15.0, 0.0)), Vec4::Zero());
  const Vec4 at_start = disturbance_force(d, 15.0);
  EXPECT_DOUBLE_EQ(at_start[0], -3.0);
  EXPECT_NEAR(at_start[1], 2.0, 1e-9);  // cos(2 pi 10 * 15) = 1
  EXPECT_DOUBLE_EQ(at_start[2], -5.0);
  EXPECT_NEAR(at_start[3], 0.0, 1e-9);
}

// rho_v = 2 cos(2 pi f t), rho_r = 3 sin(2 pi f t) with f = 10 Hz, in absolute time.
TEST(Disturbance, SinusoidsFollowAbsoluteTimeAtTenHertz) {
  const DisturbanceConfig d = paper();
  for (const double t : {15.0125, 15.025, 16.07, 33.3}) {
    const double ph = 2.0 * std::numbers::pi * 10.0 * t;
    const Vec4 rho = disturbance_force(d, t);
    EXPECT_DOUBLE_EQ(rho[0], -3.0);
    EXPECT_NEAR(rho[1], 2.0 * std::cos(ph), 1e-12) << t;
    EXPECT_DOUBLE_EQ(rho[2], -5.0);
    EXPECT_NEAR(rho[3], 3.0 * std::sin(ph), 1e-12) << t;
  }
  EXPECT_NEAR(disturbance_force(d, 15.025)[3], 3.0, 1e-9);  // quarter period after 15 s
}

// Disabled means zero at every time; every value and the start are configurable.
TEST(Disturbance, DisabledGivesZeroAndValuesAreConfigurable) {
  DisturbanceConfig d = paper();
  d.enabled = false;
  EXPECT_EQ(disturbance_force(d, 20.0), Vec4::Zero());
  d.enabled = true;
  d.start_s = 2.0;
  d.surge_n = 7.0;
  d.sway_amplitude_n = 1.0;
  d.heave_n = 4.0;
  d.yaw_amplitude_nm = 0.5;
  d.frequency_hz = 0.0;
  EXPECT_EQ(disturbance_force(d, 1.99), Vec4::Zero());
  EXPECT_EQ(disturbance_force(d, 2.0), Vec4(7.0, 1.0, 4.0, 0.0));
}

// The disturbance is added to the generalized force: a constant rho moves the plant exactly as
// the same constant force does, and only from the start time on.
TEST(Disturbance, EntersThePlantAsAnAddedForceFromStartTime) {
  const auv::control::VehicleParams p{};
  DisturbanceConfig d = paper();
  d.frequency_hz = 0.0;  // constant rho = (-3, 2, -5, 0)
  d.start_s = 0.0;
  auv::sim::Plant disturbed(p, d, 1e-3, auv::sim::PlantState{});
  auv::sim::Plant forced(p, DisturbanceConfig{}, 1e-3, auv::sim::PlantState{});
  disturbed.advance(Vec4::Zero(), 0.0, 3.0);
  forced.advance(Vec4(-3.0, 2.0, -5.0, 0.0), 0.0, 3.0);
  EXPECT_EQ(disturbed.state().body_vel, forced.state().body_vel);
  EXPECT_EQ(disturbed.state().pose, forced.state().pose);

  d.start_s = 1.0;
  auv::control::VehicleParams neutral = p;
  neutral.buoyancy_w_n = 0.0;
  auv::sim::Plant late(neutral, d, 1e-3, auv::sim::PlantState{});
  late.advance(Vec4::Zero(), 0.0, 1.0);
  EXPECT_EQ(late.state().body_vel, Vec4::Zero());
  late.advance(Vec4::Zero(), 1.0, 0.1);
  EXPECT_LT(late.state().body_vel[0], 0.0);
  EXPECT_GT(late.state().body_vel[1], 0.0);
  EXPECT_LT(late.state().body_vel[2], 0.0);
}

}  // namespace
