// The plant against closed-form solutions of eqs 3-10 and the order of its RK4 integrator.
#include "auv/sim/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "auv/control/types.hpp"

namespace {

using auv::control::Vec4;
using auv::control::VehicleParams;
using auv::sim::DisturbanceConfig;
using auv::sim::Plant;
using auv::sim::PlantState;

/// Pure surge with linear + quadratic drag, m du = -k u - q u^2 (u > 0). Separating variables,
/// u(t) = k / (q (B e^{k t / m} - 1)) with B = 1 + k / (q u0), and integrating u,
/// x(t) = (m / q) ln((1 - e^{-k t / m} / B) / (1 - 1 / B)).
struct SurgeDecay {
  double m, k, q, u0;
  double b() const { return 1.0 + k / (q * u0); }
  double u(double t) const { return k / (q * (b() * std::exp(k * t / m) - 1.0)); }
  double x(double t) const {
    return (m / q) * std::log((1.0 - std::exp(-k * t / m) / b()) / (1.0 - 1.0 / b()));
  }
};

PlantState surge_start(double u0) {
  PlantState s;
  s.body_vel[0] = u0;
  return s;
}

double surge_error_after(const VehicleParams& p, double u0, double t_end_s, double step_s) {
  Plant plant(p, DisturbanceConfig{}, step_s, surge_start(u0));
  plant.advance(Vec4::Zero(), 0.0, t_end_s);
  const SurgeDecay exact{p.m_u_kg, p.k_u, p.k_uu, u0};
  return std::abs(plant.state().body_vel[0] - exact.u(t_end_s));
}

// Surge speed and position follow the closed form of linear + quadratic drag decay.
TEST(Plant, SurgeDecayMatchesClosedForm) {
  const VehicleParams p{};
  const double u0 = 1.5;
  Plant plant(p, DisturbanceConfig{}, 1e-3, surge_start(u0));
  const SurgeDecay exact{p.m_u_kg, p.k_u, p.k_uu, u0};
  for (int k = 0; k < 200; ++k) {
    plant.advance(Vec4::Zero(), 0.05 * k, 0.05);
  }
  const double t = 10.0;
  EXPECT_NEAR(plant.state().body_vel[0], exact.u(t), 1e-10);
  EXPECT_NEAR(plant.state().pose[0], exact.x(t), 1e-9);
  EXPECT_LT(plant.state().body_vel[0], 0.2 * u0);  // it really decayed
  EXPECT_DOUBLE_EQ(plant.state().body_vel[1], 0.0);
  EXPECT_DOUBLE_EQ(plant.state().pose[1], 0.0);
  EXPECT_DOUBLE_EQ(plant.state().pose[3], 0.0);
}

// A constant heave force settles at the root of q w^2 + k w = F + W (buoyancy included).
TEST(Plant, HeaveReachesTerminalVelocityUnderConstantForce) {
  const VehicleParams p{};
  const double force_n = 100.0;
  const double net_n = force_n + p.buoyancy_w_n;
  const double w_terminal =
      (-p.k_w + std::sqrt(p.k_w * p.k_w + 4.0 * p.k_ww * net_n)) / (2.0 * p.k_ww);
  Plant plant(p, DisturbanceConfig{}, 1e-3, PlantState{});
  const Vec4 f(0.0, 0.0, force_n, 0.0);
  for (int k = 0; k < 600; ++k) {
    plant.advance(f, 0.1 * k, 0.1);
  }
  EXPECT_NEAR(plant.state().body_vel[2], w_terminal, 1e-9);
  EXPECT_GT(plant.state().pose[2], 0.9 * w_terminal * 60.0 - 10.0);  // z grows (down)
}

// Buoyancy alone (W = -5 N, F = 0) makes the vehicle rise: w settles at the negative root.
TEST(Plant, NetBuoyancyAloneMakesTheVehicleRise) {
  const VehicleParams p{};
  const double w_terminal =
      -(-p.k_w + std::sqrt(p.k_w * p.k_w + 4.0 * p.k_ww * -p.buoyancy_w_n)) / (2.0 * p.k_ww);
  Plant plant(p, DisturbanceConfig{}, 1e-3, PlantState{});
  for (int k = 0; k < 300; ++k) {  // linearised time constant m_w / (k_w + 2 k_ww |w|) = 6.3 s
    plant.advance(Vec4::Zero(), 1.0 * k, 1.0);
  }
  EXPECT_NEAR(plant.state().body_vel[2], w_terminal, 1e-9);
  EXPECT_LT(plant.state().pose[2], 0.0);
}

// Yaw rate decays with k_r, k_rr like surge does with k_u, k_uu, and psi integrates it.
TEST(Plant, YawRateDecayMatchesClosedForm) {
  const VehicleParams p{};
  const double r0 = 0.8;
  PlantState s;
  s.body_vel[3] = r0;
  Plant plant(p, DisturbanceConfig{}, 1e-3, s);
  plant.advance(Vec4::Zero(), 0.0, 5.0);
  const SurgeDecay exact{p.i_r_kgm2, p.k_r, p.k_rr, r0};
  EXPECT_NEAR(plant.state().body_vel[3], exact.u(5.0), 1e-10);
  EXPECT_NEAR(plant.state().pose[3], exact.x(5.0), 1e-9);
}

// With m_u = m_v and no drag, a spinning vehicle keeps its inertial velocity: the body velocity
// rotates against psi (Coriolis terms of eqs 3-4) and J(psi) maps it back to a straight line.
TEST(Plant, SpinningIsotropicBodyTranslatesInAStraightLine) {
  VehicleParams p{};
  p.m_v_kg = p.m_u_kg;
  p.k_u = p.k_uu = p.k_v = p.k_vv = p.k_r = p.k_rr = 0.0;
  const double u0 = 0.7;
  const double r0 = 0.9;
  PlantState s;
  s.body_vel = Vec4(u0, 0.0, 0.0, r0);
  Plant plant(p, DisturbanceConfig{}, 1e-3, s);
  const double t = 7.3;
  plant.advance(Vec4::Zero(), 0.0, t);
  const PlantState& e = plant.state();
  EXPECT_NEAR(e.pose[3], r0 * t, 1e-12);
  EXPECT_NEAR(e.pose[0], u0 * t, 1e-9);
  EXPECT_NEAR(e.pose[1], 0.0, 1e-9);
  EXPECT_NEAR(e.body_vel[0], u0 * std::cos(r0 * t), 1e-9);
  EXPECT_NEAR(e.body_vel[1], -u0 * std::sin(r0 * t), 1e-9);
  EXPECT_DOUBLE_EQ(e.body_vel[3], r0);
}

// Surging at heading psi moves the vehicle along (cos psi, sin psi) in the inertial frame.
TEST(Plant, BodySurgeMapsThroughHeadingToInertialVelocity) {
  const VehicleParams p{};
  const double psi = 0.6;
  PlantState s;
  s.pose[3] = psi;
  s.body_vel[0] = 1.0;
  Plant plant(p, DisturbanceConfig{}, 1e-3, s);
  plant.advance(Vec4::Zero(), 0.0, 2.0);
  const SurgeDecay exact{p.m_u_kg, p.k_u, p.k_uu, 1.0};
  EXPECT_NEAR(plant.state().pose[0], std::cos(psi) * exact.x(2.0), 1e-9);
  EXPECT_NEAR(plant.state().pose[1], std::sin(psi) * exact.x(2.0), 1e-9);
}

// Halving the RK4 step divides the global error by about 2^4 = 16 (fourth order).
TEST(Plant, Rk4ErrorShrinksSixteenfoldWhenStepHalves) {
  const VehicleParams p{};
  const double u0 = 3.0;
  const double t_end = 2.0;
  const double e1 = surge_error_after(p, u0, t_end, 0.1);
  const double e2 = surge_error_after(p, u0, t_end, 0.05);
  const double e3 = surge_error_after(p, u0, t_end, 0.025);
  ASSERT_GT(e3, 1e-12);  // still far above rounding, so the ratios mean something
  EXPECT_NEAR(e1 / e2, 16.0, 1.5) << e1 << " " << e2;
  EXPECT_NEAR(e2 / e3, 16.0, 1.0) << e2 << " " << e3;
}

// advance() splits a period into ceil(period / inner_step_max) equal steps.
TEST(Plant, AdvanceUsesWholeNumberOfInnerStepsPerPeriod) {
  const VehicleParams p{};
  Plant a(p, DisturbanceConfig{}, 1e-3, PlantState{});
  a.advance(Vec4::Zero(), 0.0, 0.05);
  EXPECT_EQ(a.inner_steps(), 50U);
  a.advance(Vec4::Zero(), 0.05, 0.1);
  EXPECT_EQ(a.inner_steps(), 150U);
  Plant b(p, DisturbanceConfig{}, 0.03, PlantState{});
  b.advance(Vec4::Zero(), 0.0, 0.05);
  EXPECT_EQ(b.inner_steps(), 2U);
}

// The force is held over the whole period: one advance equals n manual RK4 steps with it.
TEST(Plant, ForceIsHeldConstantOverThePeriod) {
  const VehicleParams p{};
  const Vec4 f(40.0, -25.0, 60.0, 7.0);
  Plant plant(p, DisturbanceConfig{}, 0.01, PlantState{});
  plant.advance(f, 0.0, 0.05);
  PlantState manual;
  for (int i = 0; i < 5; ++i) {
    manual = auv::sim::rk4_step(p, DisturbanceConfig{}, 0.01 * i, manual, f, 0.01);
  }
  EXPECT_EQ(plant.state().pose, manual.pose);
  EXPECT_EQ(plant.state().body_vel, manual.body_vel);
  EXPECT_GT(plant.state().body_vel[0], 0.0);
}

}  // namespace
