// Time-delay estimation of the lumped unknown dynamics H (paper eq 44) from a fixed-capacity
// history of applied force and measured body velocity.
//
// With Mbar dxi2 + H = F (eq 37) and a zero-order-held force F_k over [t_k, t_k+1):
//   Hhat_k = F_{k-d-1} - Mbar (xi2_{k-d} - xi2_{k-d-1}) / Ts,    d = round(h / Ts)
// or, when the estimator measured the mean acceleration a_{k-d} over [t_{k-d-1}, t_{k-d}]
// (push(body_vel, body_acc)), Hhat_k = F_{k-d-1} - Mbar a_{k-d}: the same quantity without the
// difference of two velocity samples (which a 3 Hz DVL held between samples turns into spikes).
// i.e. H over the sampling interval that ends at t - h, using the force that was held over that
// same interval (see docs/control.md for why the force index is k-d-1).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "auv/control/types.hpp"

namespace auv::control {

/// History length in sampling periods. Bounds the delay: d + 1 < capacity (validate() checks).
inline constexpr std::size_t kTdeHistoryCapacity = 128;
static_assert(kTdeHistoryCapacity >= 64, "TDE history must cover at least 64 periods");
static_assert((kTdeHistoryCapacity & (kTdeHistoryCapacity - 1)) == 0,
              "TDE history capacity must be a power of two (index masking)");

/// Largest delay in periods the history supports.
inline constexpr int kTdeMaxDelayPeriods = static_cast<int>(kTdeHistoryCapacity) - 2;

class TimeDelayEstimator {
 public:
  TimeDelayEstimator() = default;
  /// Preconditions: 1 <= delay_periods <= kTdeMaxDelayPeriods, dt_s > 0, mbar > 0 (validated).
  TimeDelayEstimator(const Vec4& mbar, int delay_periods, double dt_s)
      : mbar_(mbar), delay_periods_(delay_periods), inv_dt_(1.0 / dt_s) {}

  /// Appends this period's measured body velocity (must be finite) with a zero force; the force
  /// is filled by set_last_force() once known.
  void push(const Vec4& body_vel) { push_slot(body_vel, true, Vec4::Zero(), false); }
  /// Appends this period's body velocity with the measured mean of d xi2/dt over the period
  /// that ends now (both finite). Hhat then uses that acceleration for this period instead of
  /// the difference of this and the previous velocity.
  void push(const Vec4& body_vel, const Vec4& body_acc) {
    push_slot(body_vel, true, body_acc, true);
  }
  /// Appends a period with no usable velocity sample (invalid input): a gap.
  void push_gap() { push_slot(Vec4::Zero(), false, Vec4::Zero(), false); }
  /// Sets the force held over the newest period (the applied force). Ignored when empty.
  void set_last_force(const Vec4& force) {
    if (count_ > 0) {
      slots_[index_of(0)].force = force;
    }
  }

  /// Hhat for the newest period. Zero until d + 2 periods are stored; across a gap in the needed
  /// samples, the last good estimate is held.
  Vec4 estimate() {
    const std::size_t need = static_cast<std::size_t>(delay_periods_) + 2U;
    if (count_ < need) {
      return Vec4::Zero();
    }
    const std::size_t lag = static_cast<std::size_t>(delay_periods_);
    const Slot& newer = slots_[index_of(lag)];
    const Slot& older = slots_[index_of(lag + 1U)];
    if (newer.vel_valid && (older.vel_valid || newer.acc_valid)) {
      const Vec4 dxi2 =
          newer.acc_valid ? newer.body_acc : Vec4((newer.body_vel - older.body_vel) * inv_dt_);
      const Vec4 h = older.force - mbar_.cwiseProduct(dxi2);
      if (h.allFinite()) {
        last_estimate_ = h;
      }
    }
    return last_estimate_;
  }

  /// Number of stored periods (saturates at the capacity).
  std::size_t size() const { return count_; }
  int delay_periods() const { return delay_periods_; }
  void reset() {
    count_ = 0;
    head_ = 0;
    last_estimate_.setZero();
  }

 private:
  struct Slot {
    Vec4 force = Vec4::Zero();
    Vec4 body_vel = Vec4::Zero();
    Vec4 body_acc = Vec4::Zero();  ///< mean d xi2/dt over the period ending at this slot
    bool vel_valid = false;
    bool acc_valid = false;
  };

  void push_slot(const Vec4& body_vel, bool valid, const Vec4& body_acc, bool acc_valid) {
    head_ = (head_ + 1U) & (kTdeHistoryCapacity - 1U);
    Slot& s = slots_[head_];
    s.force.setZero();
    s.body_vel = body_vel;
    s.vel_valid = valid;
    s.body_acc = body_acc;
    s.acc_valid = acc_valid;
    if (count_ < kTdeHistoryCapacity) {
      ++count_;
    }
  }
  /// Slot index of the period `lag` periods before the newest (lag < count_).
  std::size_t index_of(std::size_t lag) const {
    return (head_ + kTdeHistoryCapacity - lag) & (kTdeHistoryCapacity - 1U);
  }

  std::array<Slot, kTdeHistoryCapacity> slots_{};
  Vec4 mbar_ = Vec4::Ones();
  Vec4 last_estimate_ = Vec4::Zero();
  int delay_periods_ = 1;
  double inv_dt_ = 1.0;
  std::size_t head_ = 0;
  std::size_t count_ = 0;
};

}  // namespace auv::control
