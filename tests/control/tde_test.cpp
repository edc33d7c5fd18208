// Time-delay estimation (eq 44): recovery of an unknown H within what the delay allows.
#include "auv/control/tde.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace auv::control {
namespace {

/// A synthetic 4-DOF plant Mbar dxi2 = F - H(t) with a slowly varying unknown H (N, N m).
struct SyntheticPlant {
  Vec4 mbar = (Vec4() << 200.0, 200.0, 200.0, 50.0).finished();
  Vec4 amp = (Vec4() << 40.0, -25.0, 15.0, 6.0).finished();
  Vec4 bias = (Vec4() << -3.0, 10.0, -60.0, 1.5).finished();
  Vec4 omega = (Vec4() << 0.5, 0.8, 0.3, 1.1).finished();  // rad/s

  Vec4 h(double t) const { return bias + amp.cwiseProduct((omega * t).array().sin().matrix()); }
  /// Integral of H over [t0, t0 + dt].
  Vec4 h_integral(double t0, double dt) const {
    const Vec4 c0 = (omega * t0).array().cos().matrix();
    const Vec4 c1 = (omega * (t0 + dt)).array().cos().matrix();
    return bias * dt + amp.cwiseProduct((c0 - c1).cwiseQuotient(omega));
  }
  /// max |dH/dt| per axis.
  Vec4 h_rate_max() const { return amp.cwiseAbs().cwiseProduct(omega); }
};

/// A deliberately busy force sequence (steps and a chirp), so F and dxi2 are far from H.
Vec4 test_force(int k) {
  const double t = 0.05 * k;
  Vec4 f;
  f << 150.0 * std::sin(0.9 * t * t), (k / 7) % 2 == 0 ? 120.0 : -80.0, 300.0 * std::cos(2.3 * t),
      20.0 * std::sin(5.0 * t);
  return f;
}

// With h = d Ts, the estimate is H averaged over the period ending at t - h, so
// |H(t) - Hhat(t)| <= (h + Ts) max|dH/dt| (delay plus one period of differencing), per axis.
TEST(Tde, RecoversSlowlyVaryingHWithinDelayBound) {
  const SyntheticPlant plant;
  for (const double ts : {0.05, 0.1}) {
    for (const int d : {2, 4, 8, 16}) {
      TimeDelayEstimator tde(plant.mbar, d, ts);
      Vec4 xi2 = Vec4::Zero();
      const Vec4 bound = (d * ts + ts) * plant.h_rate_max() + Vec4::Constant(1e-6);
      Vec4 worst = Vec4::Zero();
      for (int k = 0; k < 1000; ++k) {
        const double t = k * ts;
        tde.push(xi2);
        const Vec4 hhat = tde.estimate();
        const Vec4 f = test_force(k);
        tde.set_last_force(f);
        if (k >= d + 1) {
          worst = worst.cwiseMax((plant.h(t) - hhat).cwiseAbs());
        } else {
          EXPECT_EQ(hhat, Vec4::Zero()) << "estimate before enough history, k=" << k;
        }
        xi2 += (f * ts - plant.h_integral(t, ts)).cwiseQuotient(plant.mbar);
      }
      for (Eigen::Index i = 0; i < 4; ++i) {
        EXPECT_LE(worst(i), bound(i)) << "Ts=" << ts << " d=" << d << " axis " << i;
      }
      // The bound is not vacuous: the error really grows with the delay.
      EXPECT_GT(worst.maxCoeff(), 0.3 * (d * ts) * plant.h_rate_max().minCoeff());
    }
  }
}

// A constant H is recovered exactly (to rounding) once the history is long enough.
TEST(Tde, RecoversConstantHExactly) {
  SyntheticPlant plant;
  plant.amp.setZero();
  const double ts = 0.1;
  TimeDelayEstimator tde(plant.mbar, 4, ts);
  Vec4 xi2 = Vec4::Zero();
  for (int k = 0; k < 300; ++k) {
    tde.push(xi2);
    const Vec4 hhat = tde.estimate();
    if (k >= 5) {
      EXPECT_LT((hhat - plant.bias).cwiseAbs().maxCoeff(), 1e-9) << k;
    }
    const Vec4 f = test_force(k);
    tde.set_last_force(f);
    xi2 += (f * ts - plant.h_integral(k * ts, ts)).cwiseQuotient(plant.mbar);
  }
  EXPECT_EQ(tde.size(), kTdeHistoryCapacity);
}

// A gap (refused input) in the needed samples holds the last good estimate, never NaN.
TEST(Tde, GapHoldsLastEstimate) {
  SyntheticPlant plant;
  plant.amp.setZero();
  const double ts = 0.05;
  const int d = 3;
  TimeDelayEstimator tde(plant.mbar, d, ts);
  Vec4 xi2 = Vec4::Zero();
  Vec4 last_good = Vec4::Zero();
  for (int k = 0; k < 40; ++k) {
    if (k == 20) {
      tde.push_gap();
    } else {
      tde.push(xi2);
    }
    const Vec4 hhat = tde.estimate();
    ASSERT_TRUE(hhat.allFinite());
    if (k == 20 + d || k == 20 + d + 1) {
      EXPECT_EQ(hhat, last_good) << "the gap is one of the two samples needed, k=" << k;
    } else if (k >= d + 1) {
      EXPECT_LT((hhat - plant.bias).cwiseAbs().maxCoeff(), 1e-9) << k;
    }
    last_good = hhat;
    const Vec4 f = k == 20 ? Vec4::Zero() : test_force(k);  // a refused step applies nothing
    tde.set_last_force(f);
    xi2 += (f * ts - plant.h_integral(k * ts, ts)).cwiseQuotient(plant.mbar);
  }
  EXPECT_LT((last_good - plant.bias).cwiseAbs().maxCoeff(), 1e-9);
}

// reset() empties the history: the estimate is zero again until it refills.
TEST(Tde, ResetClearsHistory) {
  TimeDelayEstimator tde(Vec4::Constant(100.0), 2, 0.1);
  for (int k = 0; k < 10; ++k) {
    tde.push(Vec4::Constant(0.1 * k));
    tde.set_last_force(Vec4::Constant(50.0));
  }
  EXPECT_NE(tde.estimate(), Vec4::Zero());
  tde.reset();
  EXPECT_EQ(tde.size(), 0U);
  tde.push(Vec4::Zero());
  EXPECT_EQ(tde.estimate(), Vec4::Zero());
}

}  // namespace
}  // namespace auv::control
