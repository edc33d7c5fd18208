// Actuator limits and conditional-integration anti-windup shared by every law.
//
// The limiter clamps the requested body force to |F_i| <= limit_i (limit 0 or inf = no limit).
// The windup guard remembers, for the last step, the force the law requested and the force that
// was applied (own limit, or what report_applied() says the thrust allocation produced). An
// integrator increment is then admitted per body axis only if it does not push that axis
// further into saturation (conditional integration).
#pragma once

#include <cmath>
#include <cstdint>

#include "auv/control/types.hpp"

namespace auv::control {

/// True when limit_i bounds axis i (finite and > 0).
inline bool axis_limited(double limit) {
  return std::isfinite(limit) && limit > 0.0;
}

/// Clamps `force` to the limits; sets bit i of saturated_mask for each clamped axis.
inline Vec4 limit_force(const Vec4& force, const Vec4& limit, std::uint8_t& saturated_mask) {
  Vec4 out = force;
  saturated_mask = 0;
  for (Eigen::Index i = 0; i < 4; ++i) {
    if (axis_limited(limit(i)) && std::abs(force(i)) > limit(i)) {
      out(i) = std::copysign(limit(i), force(i));
      saturated_mask = static_cast<std::uint8_t>(saturated_mask | (1U << static_cast<unsigned>(i)));
    }
  }
  return out;
}

class WindupGuard {
 public:
  WindupGuard() = default;
  explicit WindupGuard(double tolerance_n) : tolerance_n_(tolerance_n) {}

  /// Records the step's requested (unlimited) and applied (limited) force.
  void record(const Vec4& requested, const Vec4& applied) {
    requested_ = requested;
    applied_ = applied;
  }
  /// Replaces the applied force of the last step (from report_applied()).
  void set_applied(const Vec4& applied) { applied_ = applied; }

  /// Bit i set: axis i was short of its request by more than the tolerance last step.
  std::uint8_t saturated_mask() const {
    std::uint8_t mask = 0;
    for (Eigen::Index i = 0; i < 4; ++i) {
      if (std::abs(requested_(i) - applied_(i)) > tolerance_n_) {
        mask = static_cast<std::uint8_t>(mask | (1U << static_cast<unsigned>(i)));
      }
    }
    return mask;
  }

  /// The body-frame force increment an integrator step would cause, with every component that
  /// would deepen saturation set to zero. `blocked` tells whether anything was removed.
  Vec4 admissible(const Vec4& d_force, bool& blocked) const {
    Vec4 out = d_force;
    blocked = false;
    for (Eigen::Index i = 0; i < 4; ++i) {
      const double shortfall = requested_(i) - applied_(i);
      if (std::abs(shortfall) > tolerance_n_ && d_force(i) * shortfall > 0.0) {
        out(i) = 0.0;
        blocked = true;
      }
    }
    return out;
  }

  void reset() {
    requested_.setZero();
    applied_.setZero();
  }

 private:
  Vec4 requested_ = Vec4::Zero();
  Vec4 applied_ = Vec4::Zero();
  double tolerance_n_ = 0.1;
};

}  // namespace auv::control
