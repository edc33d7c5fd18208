// Time-delay control (TDC) of Kim et al. 2016 (the paper's source of the Cyclops parameters),
// the peer baseline of GSTA+TDE: the same time-delay estimate of H with the same Mbar and delay
// h, taken in full (Delta = 1, as TDC does), under a PD error law instead of the GSTA:
//   F = Mbar J^-1 (ddzeta1_d + Kd de + Kp e - dJ xi2) + Hhat,   Hhat = F(t-h) - Mbar dxi2(t-h)
// With an exact estimate (Hhat = H, eq 37) the error obeys e'' + Kd e' + Kp e = 0 per axis; the
// estimation error H - Hhat enters as J Mbar^-1 (H - Hhat). Contract of update(): controller.hpp.
// Allocation-free: fixed-size members only (the TDE history is a std::array).
#pragma once

#include "auv/control/controller.hpp"
#include "auv/control/saturation.hpp"
#include "auv/control/sliding_errors.hpp"
#include "auv/control/tde.hpp"

namespace auv::control {

class TdcController {
 public:
  explicit TdcController(const ControllerConfig& cfg);
  ControlOutput update(const ReferenceSample& ref, const StateEstimate& x);
  /// The force applied for the last update() (after saturation) becomes the TDE history's force
  /// for that period. Returns false, counting a rejection, for a non-finite force or before any
  /// step; false silently after a refused step.
  bool report_applied(const Vec4& applied_force);
  /// Replaces the force the TDE history holds for the latest period (finite forces only).
  void report_delivered(const Vec4& delivered_force) {
    if (delivered_force.allFinite()) {
      tde_.set_last_force(delivered_force);
    }
  }
  void reset();
  const ControllerStats& stats() const { return stats_; }
  const TimeDelayEstimator& tde() const { return tde_; }

 private:
  TdcGains gains_{};
  Vec4 mbar_ = Vec4::Ones();
  Vec4 force_limit_ = Vec4::Zero();
  TimeDelayEstimator tde_{};
  bool has_step_ = false;
  bool last_step_valid_ = false;
  ControllerStats stats_{};
};

}  // namespace auv::control
