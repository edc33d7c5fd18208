// Generalized super-twisting algorithm (GSTA, paper eqs 32-34), per axis, discretised at the
// sampling period. Header-only pure functions plus a small fixed-size state class.
//
// Continuous law:  theta = -K1 phi1(sigma) + lambda,  d lambda/dt = -K2 phi2(sigma).
// Discrete law (explicit Euler, as implemented):
//   theta_k      = -K1 phi1(sigma_k) + lambda_k
//   lambda_{k+1} = lambda_k - Ts K2 phi2(sigma_k)     (possibly reduced by anti-windup)
#pragma once

#include <cmath>

#include "auv/control/controller.hpp"
#include "auv/control/types.hpp"

namespace auv::control {

/// sgn of eq 34 with the choice sgn(0) = 0 (alpha = 0); NaN maps to 0.
inline double sign_or_zero(double s) {
  if (s > 0.0) {
    return 1.0;
  }
  if (s < 0.0) {
    return -1.0;
  }
  return 0.0;
}

/// phi1(s) = mu1 |s|^(1/2) sgn(s) + mu2 s (eq 33).
inline double gsta_phi1(double s, double mu1, double mu2) {
  return mu1 * std::sqrt(std::abs(s)) * sign_or_zero(s) + mu2 * s;
}

/// phi2(s) = mu1^2/2 sgn(s) + 3/2 mu1 mu2 |s|^(1/2) sgn(s) + mu2^2 s (eq 33) = phi1'(s) phi1(s).
inline double gsta_phi2(double s, double mu1, double mu2) {
  const double sg = sign_or_zero(s);
  return 0.5 * mu1 * mu1 * sg + 1.5 * mu1 * mu2 * std::sqrt(std::abs(s)) * sg + mu2 * mu2 * s;
}

/// The four-axis GSTA state (lambda). No heap; all members fixed-size.
class Gsta {
 public:
  Gsta() = default;
  Gsta(const GstaGains& gains, double dt_s) : gains_(gains), dt_s_(dt_s) {}

  /// theta_k for sliding variable sigma (inertial frame, m/s or rad/s). sigma must be finite.
  Vec4 theta(const Vec4& sigma) const {
    Vec4 out;
    for (Eigen::Index i = 0; i < 4; ++i) {
      out(i) = -gains_.k1(i) * gsta_phi1(sigma(i), gains_.mu1(i), gains_.mu2(i)) + lambda_(i);
    }
    return out;
  }

  /// The explicit-Euler step of lambda for sigma: -Ts K2 phi2(sigma). Not applied here.
  Vec4 increment(const Vec4& sigma) const {
    Vec4 out;
    for (Eigen::Index i = 0; i < 4; ++i) {
      out(i) = -dt_s_ * gains_.k2(i) * gsta_phi2(sigma(i), gains_.mu1(i), gains_.mu2(i));
    }
    return out;
  }

  /// lambda += d_lambda. A non-finite d_lambda is refused (returns false, lambda unchanged).
  bool integrate(const Vec4& d_lambda) {
    if (!d_lambda.allFinite()) {
      return false;
    }
    lambda_ += d_lambda;
    return true;
  }

  const Vec4& lambda() const { return lambda_; }
  void reset() { lambda_.setZero(); }

 private:
  GstaGains gains_{};
  double dt_s_ = 0.05;
  Vec4 lambda_ = Vec4::Zero();
};

}  // namespace auv::control
