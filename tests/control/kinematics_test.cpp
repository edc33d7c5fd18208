// Kinematics (J, J^-1, dJ/dt, yaw wrapping) and the hydrodynamic model functions.
#include "auv/control/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "auv/control/model.hpp"

namespace auv::control {
namespace {

constexpr double kPi = std::numbers::pi;

// J^-1 really inverts J at any heading, including large and negative angles.
TEST(Kinematics, JInverseTimesJIsIdentity) {
  for (const double psi : {0.0, 0.3, -1.2, kPi / 2.0, kPi, -kPi, 2.9, 7.5, -123.4, 1e4}) {
    const Mat4 product = rotation_j_inv(psi) * rotation_j(psi);
    EXPECT_LT((product - Mat4::Identity()).norm(), 1e-14) << "psi=" << psi;
    EXPECT_LT((rotation_j(psi) * rotation_j_inv(psi) - Mat4::Identity()).norm(), 1e-14);
  }
}

// J maps body surge at heading pi/2 (east in NED) to inertial +y, and leaves heave and yaw alone.
TEST(Kinematics, JRotatesSurgeIntoHeading) {
  const Vec4 body = (Vec4() << 1.0, 0.0, 0.5, 0.2).finished();
  const Vec4 inertial = rotation_j(kPi / 2.0) * body;
  EXPECT_NEAR(inertial(kDofX), 0.0, 1e-15);
  EXPECT_NEAR(inertial(kDofY), 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(inertial(kDofZ), 0.5);
  EXPECT_DOUBLE_EQ(inertial(kDofYaw), 0.2);
}

// dJ/dt = r dJ/dpsi agrees with a central finite difference of J along psi(t) = psi0 + r t.
TEST(Kinematics, JDotMatchesCentralDifference) {
  const double h = 1e-6;
  for (const double psi : {0.0, 0.7, -2.1, 3.0}) {
    for (const double r : {0.0, 0.4, -1.5, 3.0}) {
      const Mat4 numeric = (rotation_j(psi + r * h) - rotation_j(psi - r * h)) / (2.0 * h);
      EXPECT_LT((numeric - rotation_j_dot(psi, r)).cwiseAbs().maxCoeff(), 1e-8)
          << "psi=" << psi << " r=" << r;
    }
  }
}

// The half-open interval (-pi, pi]: pi stays, -pi maps to pi, odd multiples land on the edge.
TEST(Kinematics, WrapPiEdgeCases) {
  EXPECT_DOUBLE_EQ(wrap_pi(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_pi(-kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_pi(0.0), 0.0);
  EXPECT_NEAR(wrap_pi(2.0 * kPi), 0.0, 1e-15);
  EXPECT_NEAR(wrap_pi(3.5 * kPi), -0.5 * kPi, 1e-14);
  EXPECT_NEAR(wrap_pi(-0.25), -0.25, 0.0);
  for (const double odd : {3.0 * kPi, -3.0 * kPi, 101.0 * kPi}) {
    const double w = wrap_pi(odd);
    EXPECT_GT(w, -kPi) << odd;
    EXPECT_LE(w, kPi) << odd;
    EXPECT_NEAR(std::abs(w), kPi, 1e-12) << odd;
  }
}

// Any finite angle lands in (-pi, pi] on the same point of the circle.
TEST(Kinematics, WrapPiKeepsTheAngleOnTheCircle) {
  for (int k = 0; k <= 270; ++k) {  // a = -50 rad ... 49.9 rad
    const double a = -50.0 + 0.37 * k;
    const double w = wrap_pi(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::cos(w), std::cos(a), 1e-12);
    EXPECT_NEAR(std::sin(w), std::sin(a), 1e-12);
  }
}

// Non-finite angles give NaN, so a controller's finiteness check refuses them.
TEST(Kinematics, WrapPiOfNonFiniteIsNaN) {
  EXPECT_TRUE(std::isnan(wrap_pi(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(wrap_pi(std::numeric_limits<double>::infinity())));
  EXPECT_TRUE(std::isnan(wrap_pi(-std::numeric_limits<double>::infinity())));
}

// The Coriolis terms of eqs 15-18 do no work: with damping and buoyancy zeroed, xi2 . G = 0.
TEST(Model, CoriolisTermsDoNoWork) {
  VehicleParams p;
  p.k_u = p.k_uu = p.k_v = p.k_vv = p.k_w = p.k_ww = p.k_r = p.k_rr = 0.0;
  p.buoyancy_w_n = 0.0;
  const Vec4 xi2 = (Vec4() << 0.8, -0.5, 0.3, 0.6).finished();
  EXPECT_NEAR(xi2.dot(hydrodynamics_g(p, xi2)), 0.0, 1e-12);
}

// At rest G is the buoyancy alone, in heave; drag opposes motion on every axis.
TEST(Model, GAtRestIsBuoyancyAndDragOpposesMotion) {
  const VehicleParams p;
  const Vec4 g0 = hydrodynamics_g(p, Vec4::Zero());
  EXPECT_EQ(g0, (Vec4() << 0.0, 0.0, p.buoyancy_w_n, 0.0).finished());
  for (Eigen::Index i = 0; i < 4; ++i) {
    Vec4 v = Vec4::Zero();
    v(i) = 0.5;
    EXPECT_LT(hydrodynamics_g(p, v)(i) - g0(i), 0.0) << "axis " << i;
    v(i) = -0.5;
    EXPECT_GT(hydrodynamics_g(p, v)(i) - g0(i), 0.0) << "axis " << i;
  }
  EXPECT_EQ(mass_diagonal(p), (Vec4() << p.m_u_kg, p.m_v_kg, p.m_w_kg, p.i_r_kgm2).finished());
}

}  // namespace
}  // namespace auv::control

namespace auv::control {
namespace {

// The one-evaluation set equals the three separate functions.
TEST(Kinematics, RotationSetMatchesTheSeparateFunctions) {
  for (const double psi : {0.0, 1.1, -2.7, 40.0}) {
    for (const double r : {0.0, -0.8, 2.2}) {
      const RotationSet set = rotation_set(psi, r);
      EXPECT_EQ(set.j, rotation_j(psi));
      EXPECT_EQ(set.j_inv, rotation_j_inv(psi));
      EXPECT_EQ(set.j_dot, rotation_j_dot(psi, r));
    }
  }
}

}  // namespace
}  // namespace auv::control
