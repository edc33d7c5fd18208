// GSTA (eqs 32-34): the shape functions and finite-time convergence within the bound of eq 70.
#include "auv/control/gsta.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "auv/control/controller.hpp"

namespace auv::control {
namespace {

// phi2 = phi1' phi1 (the identity the Lyapunov proof rests on), by central differences.
TEST(Gsta, Phi2IsPhi1DerivativeTimesPhi1) {
  for (const double mu1 : {0.0, 0.5, 1.0, 2.0}) {
    for (const double mu2 : {0.0, 0.3, 1.0, 2.5}) {
      for (const double s : {-3.0, -0.7, -1e-3, 2e-4, 0.05, 1.0, 4.0}) {
        const double h = 1e-6 * std::abs(s);
        const double d_phi1 = (gsta_phi1(s + h, mu1, mu2) - gsta_phi1(s - h, mu1, mu2)) / (2 * h);
        const double expected = d_phi1 * gsta_phi1(s, mu1, mu2);
        EXPECT_NEAR(gsta_phi2(s, mu1, mu2), expected, 1e-6 * (1.0 + std::abs(expected)))
            << "mu1=" << mu1 << " mu2=" << mu2 << " s=" << s;
      }
    }
  }
}

// sgn(0) = 0, so a zero sliding variable neither pushes theta nor integrates lambda.
TEST(Gsta, ZeroSlidingVariableGivesZeroTermsAndNoIntegration) {
  EXPECT_EQ(sign_or_zero(0.0), 0.0);
  EXPECT_EQ(sign_or_zero(-0.0), 0.0);
  EXPECT_EQ(sign_or_zero(std::numeric_limits<double>::quiet_NaN()), 0.0);
  EXPECT_EQ(gsta_phi1(0.0, 1.3, 0.7), 0.0);
  EXPECT_EQ(gsta_phi2(0.0, 1.3, 0.7), 0.0);
  const Gsta g(GstaGains{}, 0.05);
  EXPECT_EQ(g.increment(Vec4::Zero()), Vec4::Zero());
  EXPECT_EQ(g.theta(Vec4::Zero()), Vec4::Zero());
}

// The explicit discretisation: theta_k = -K1 phi1 + lambda_k, lambda_{k+1} = lambda_k - Ts K2 phi2.
TEST(Gsta, DiscreteStepFollowsExplicitEuler) {
  GstaGains gains;
  gains.k1 = (Vec4() << 1.0, 2.0, 3.0, 4.0).finished();
  gains.k2 = (Vec4() << 5.0, 6.0, 7.0, 8.0).finished();
  gains.mu1 = (Vec4() << 1.0, 0.5, 2.0, 1.5).finished();
  gains.mu2 = (Vec4() << 0.2, 1.0, 0.0, 3.0).finished();
  const double ts = 0.1;
  Gsta g(gains, ts);
  const Vec4 sigma = (Vec4() << 0.4, -1.1, 2.0, -0.01).finished();
  ASSERT_TRUE(g.integrate(g.increment(sigma)));
  for (Eigen::Index i = 0; i < 4; ++i) {
    const double lambda1 = -ts * gains.k2(i) * gsta_phi2(sigma(i), gains.mu1(i), gains.mu2(i));
    EXPECT_DOUBLE_EQ(g.lambda()(i), lambda1);
    EXPECT_DOUBLE_EQ(g.theta(sigma)(i),
                     -gains.k1(i) * gsta_phi1(sigma(i), gains.mu1(i), gains.mu2(i)) + lambda1);
  }
}

// A non-finite increment never enters the integrator.
TEST(Gsta, NonFiniteIncrementIsRefused) {
  Gsta g(GstaGains{}, 0.05);
  ASSERT_TRUE(g.integrate(Vec4::Constant(0.25)));
  Vec4 bad = Vec4::Zero();
  bad(2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(g.integrate(bad));
  EXPECT_EQ(g.lambda(), Vec4::Constant(0.25));
}

/// Certificate of Remark 8 for one axis: P > 0 and alpha > 0 with
///   W = [[A'P + PA + alpha P + L^2 C'C, PB], [B'P, -1]] <= 0,  A = [[-k1, 1], [-k2, 0]],
/// B = [0; 1], C = [1, 0]. P is searched among solutions of A'P + PA = -diag(q1, q2) and alpha
/// by bisection; the largest alpha found is kept (it gives the tightest eq 70 bound).
struct LyapunovCertificate {
  Eigen::Matrix2d p = Eigen::Matrix2d::Zero();
  double alpha = 0.0;
  bool feasible = false;
};

Eigen::Matrix2d solve_lyapunov(const Eigen::Matrix2d& a, const Eigen::Matrix2d& q) {
  // Column-major vec: vec(A'P) = (I (x) A') vec(P), vec(PA) = (A' (x) I) vec(P).
  const Eigen::Matrix2d at = a.transpose();
  Eigen::Matrix4d k = Eigen::Matrix4d::Zero();
  for (Eigen::Index i = 0; i < 2; ++i) {
    k.block<2, 2>(2 * i, 2 * i) += at;
    for (Eigen::Index j = 0; j < 2; ++j) {
      k.block<2, 2>(2 * i, 2 * j) += at(i, j) * Eigen::Matrix2d::Identity();
    }
  }
  const Eigen::Vector4d rhs = -Eigen::Map<const Eigen::Vector4d>(q.data());
  const Eigen::Vector4d vp = k.fullPivLu().solve(rhs);
  const Eigen::Matrix2d p = Eigen::Map<const Eigen::Matrix2d>(vp.data());
  return 0.5 * (p + p.transpose());
}

bool lmi_holds(const Eigen::Matrix2d& a, const Eigen::Matrix2d& p, double alpha, double l) {
  Eigen::Matrix3d w = Eigen::Matrix3d::Zero();
  Eigen::Matrix2d c_t_c = Eigen::Matrix2d::Zero();
  c_t_c(0, 0) = 1.0;
  w.topLeftCorner<2, 2>() = a.transpose() * p + p * a + alpha * p + l * l * c_t_c;
  const Eigen::Vector2d pb = p.col(1);
  w.topRightCorner<2, 1>() = pb;
  w.bottomLeftCorner<1, 2>() = pb.transpose();
  w(2, 2) = -1.0;
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(w).eigenvalues().maxCoeff() <= 0.0;
}

LyapunovCertificate find_certificate(double k1, double k2, double l) {
  Eigen::Matrix2d a;
  a << -k1, 1.0, -k2, 0.0;
  LyapunovCertificate best;
  // q = 1e-3 * 1.5^n below 1e3: n = 0 ... 34 (integer counters, no float induction).
  for (int n1 = 0; n1 <= 34; ++n1) {
    const double q1 = 1e-3 * std::pow(1.5, n1);
    for (int n2 = 0; n2 <= 34; ++n2) {
      const double q2 = 1e-3 * std::pow(1.5, n2);
      const Eigen::Matrix2d q = Eigen::Vector2d(q1, q2).asDiagonal();
      const Eigen::Matrix2d p = solve_lyapunov(a, q);
      if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(p).eigenvalues().minCoeff() <= 0.0 ||
          !lmi_holds(a, p, 1e-9, l)) {
        continue;
      }
      double lo = 1e-9;
      double hi = 100.0;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (lmi_holds(a, p, mid, l) ? lo : hi) = mid;
      }
      if (lo > best.alpha) {
        best = {p, lo, true};
      }
    }
  }
  return best;
}

/// Largest L (to 1 %) for which some P of the searched family certifies the LMI with alpha > 0.
double max_certified_l(double k1, double k2) {
  Eigen::Matrix2d a;
  a << -k1, 1.0, -k2, 0.0;
  const auto feasible = [&](double l) {
    // q = 1e-3 * 2^n below 1e3: n = 0 ... 19.
    for (int n1 = 0; n1 <= 19; ++n1) {
      const double q1 = 1e-3 * std::ldexp(1.0, n1);
      for (int n2 = 0; n2 <= 19; ++n2) {
        const double q2 = 1e-3 * std::ldexp(1.0, n2);
        const Eigen::Matrix2d p = solve_lyapunov(a, Eigen::Vector2d(q1, q2).asDiagonal());
        if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(p).eigenvalues().minCoeff() > 0.0 &&
            lmi_holds(a, p, 1e-9, l)) {
          return true;
        }
      }
    }
    return false;
  };
  double lo = 0.0;
  double hi = 100.0;
  while (hi - lo > 0.01 * hi) {
    const double mid = 0.5 * (lo + hi);
    (feasible(mid) ? lo : hi) = mid;
  }
  return lo;
}

// With the Table 2 gains the LMI certifies a non-trivial perturbation class (L > 0), and
// feasibility is monotone: a certified L implies every smaller one.
TEST(Gsta, Table2GainsCertifyAPerturbationBound) {
  const GstaGains gains;
  const double l_max = max_certified_l(gains.k1(0), gains.k2(0));
  RecordProperty("l_max", std::to_string(l_max));
  EXPECT_GT(l_max, 0.5);
  EXPECT_TRUE(find_certificate(gains.k1(0), gains.k2(0), 0.9 * l_max).feasible);
  EXPECT_FALSE(find_certificate(gains.k1(0), gains.k2(0), 2.0 * l_max).feasible);
}

// The Lyapunov solver itself: A'P + PA = -Q for the Table 2 gains.
TEST(Gsta, LyapunovSolverSatisfiesTheEquation) {
  Eigen::Matrix2d a;
  a << -3.0, 1.0, -5.0, 0.0;
  const Eigen::Matrix2d q = Eigen::Vector2d(2.0, 0.5).asDiagonal();
  const Eigen::Matrix2d p = solve_lyapunov(a, q);
  EXPECT_LT((a.transpose() * p + p * a + q).norm(), 1e-12);
}

// Assumptions: one axis of the closed loop d sigma = theta + delta(t) (what eq 31 leaves), a
// double integrator dx = v, dv = u + delta with u = -gamma v + theta and sigma = v + gamma x;
// delta(t) = 0.3 + 0.5 sin(2t) is Lipschitz, |d delta/dt| <= 1, which meets Remark 6's sector
// condition |beta| <= L |phi2| with L = 2/mu1^2 (|phi2| >= mu1^2/2 off s = 0); the Table 2 gains
// with the shipped mu1, mu2 of each axis; GSTA sampled at 0.1 ms (near the continuous law). The LMI
// of Remark 8 is solved here for P and alpha; the reaching time must be below the eq 70 bound, with
// mu1^2 where the paper prints mu1 (see docs/control.md), and sigma must stay at zero.
void expect_reaches_zero_within_eq70_bound(double k1, double k2, double mu1, double mu2,
                                           const char* axis_name) {
  SCOPED_TRACE(std::string("axis ") + axis_name);
  ASSERT_GT(mu1, 0.0);
  ASSERT_GT(mu2, 0.0);
  const double d_delta_max = 1.0;
  const double l = d_delta_max / (0.5 * mu1 * mu1);
  const LyapunovCertificate cert = find_certificate(k1, k2, l);
  ASSERT_TRUE(cert.feasible) << "LMI of Remark 8 infeasible for L=" << l;

  const double gamma = 1.0;
  const double dt = 1e-4;
  const double amp = 0.5;
  const double w = 2.0;
  const double bias = 0.3;
  double x = 0.0;
  double v = 1.5;  // sigma(0) = 1.5
  GstaGains axis;
  axis.k1 = Vec4::Constant(k1);
  axis.k2 = Vec4::Constant(k2);
  axis.mu1 = Vec4::Constant(mu1);
  axis.mu2 = Vec4::Constant(mu2);
  Gsta g(axis, dt);

  const double sigma0 = v + gamma * x;
  const Eigen::Vector2d chi0(gsta_phi1(sigma0, mu1, mu2), bias);  // s2(0) = lambda(0) + delta(0)
  const double v0 = chi0.dot(cert.p * chi0);
  const double lambda_min = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cert.p).eigenvalues()(0);
  const double t_bound =
      2.0 / (mu2 * cert.alpha) *
      std::log(2.0 * mu2 * std::sqrt(v0) / (mu1 * mu1 * std::sqrt(lambda_min)) + 1.0);
  ASSERT_TRUE(std::isfinite(t_bound));
  ASSERT_GT(t_bound, 0.0);

  const double tol = 1e-5;
  const double t_end = std::max(3.0 * t_bound, 10.0);
  double t_reach = -1.0;
  double max_after_bound = 0.0;
  double x_at_bound = std::numeric_limits<double>::quiet_NaN();
  for (long n = 0; static_cast<double>(n) * dt < t_end; ++n) {
    const double t = static_cast<double>(n) * dt;
    const double sigma = v + gamma * x;
    if (std::abs(sigma) <= tol && t_reach < 0.0) {
      t_reach = t;
    }
    if (t >= t_bound && std::isnan(x_at_bound)) {
      x_at_bound = x;
    }
    if (t >= t_bound) {
      max_after_bound = std::max(max_after_bound, std::abs(sigma));
    }
    const Vec4 sig = Vec4::Constant(sigma);
    const double u = -gamma * v + g.theta(sig)(0);
    g.integrate(g.increment(sig));
    // Exact zero-order-hold step of the double integrator with the analytic delta integrals.
    const double c0 = std::cos(w * t);
    const double c1 = std::cos(w * (t + dt));
    const double s0 = std::sin(w * t);
    const double s1 = std::sin(w * (t + dt));
    const double int_delta = bias * dt + amp / w * (c0 - c1);
    const double int2_delta = 0.5 * bias * dt * dt + amp / w * (dt * c0 - (s1 - s0) / w);
    x += v * dt + 0.5 * u * dt * dt + int2_delta;
    v += u * dt + int_delta;
  }
  ::testing::Test::RecordProperty(std::string("alpha_") + axis_name, std::to_string(cert.alpha));
  ::testing::Test::RecordProperty(std::string("t_bound_s_") + axis_name, std::to_string(t_bound));
  ::testing::Test::RecordProperty(std::string("t_reach_s_") + axis_name, std::to_string(t_reach));
  ASSERT_GE(t_reach, 0.0) << "sigma never reached " << tol;
  EXPECT_LE(t_reach, t_bound) << "alpha=" << cert.alpha << " lambda_min(P)=" << lambda_min;
  EXPECT_LE(max_after_bound, tol);
  // On |sigma| <= tol, dx/dt = -gamma x + sigma: x decays to within tol/gamma of the origin.
  EXPECT_LE(std::abs(x), std::abs(x_at_bound) * std::exp(-gamma * (t_end - t_bound)) + tol / gamma);
}

// Every axis's shipped (mu1, mu2) reaches sigma = 0 within its eq 70 bound (helper above).
TEST(Gsta, DrivesPerturbedDoubleIntegratorToZeroWithinEq70Bound) {
  const GstaGains gains;  // shipped defaults
  constexpr const char* kAxis[] = {"x", "y", "z", "yaw"};
  for (Eigen::Index i = 0; i < 4; ++i) {
    expect_reaches_zero_within_eq70_bound(gains.k1(i), gains.k2(i), gains.mu1(i), gains.mu2(i),
                                          kAxis[i]);
  }
}

}  // namespace
}  // namespace auv::control
