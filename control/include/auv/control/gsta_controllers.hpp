// The paper's three sliding-mode tracking laws (eqs 31, 35, 46), each a fixed-size value type.
// All share GstaCore: tracking errors, GSTA, limits and anti-windup. They differ in the mass
// used to map the desired inertial acceleration to body force and in one additive body force:
//   full model (eq 31):  F = M    J^-1 a - G(xi2)       (oracle: true M and G incl. W)
//   nominal    (eq 35):  F = Mhat J^-1 a                (Mhat = Mbar: the paper's nominal law;
//                                                      Mhat = M: "GSTA, known inertia")
//   GSTA + TDE (eq 46):  F = Mbar J^-1 a + Delta Hhat   (sign: see docs/control.md)
// with a = ddzeta1_d + Gamma de - dJ xi2 - theta. Contract of update(): see controller.hpp.
#pragma once

#include "auv/control/controller.hpp"
#include "auv/control/gsta.hpp"
#include "auv/control/saturation.hpp"
#include "auv/control/sliding_errors.hpp"
#include "auv/control/tde.hpp"

namespace auv::control {

class GstaCore {
 public:
  GstaCore() = default;
  /// mass: the diagonal mapping the desired acceleration to force (M, Mhat or Mbar).
  GstaCore(const ControllerConfig& cfg, const Vec4& mass);

  /// One law evaluation for finite inputs: `extra` is the additive body force of the law.
  /// First commits the previous valid step's lambda increment, minus any component that would
  /// deepen the saturation recorded for that step (conditional integration). On a non-finite
  /// result returns valid == false with zero force and schedules no increment.
  ControlOutput run(const ReferenceSample& ref, const StateEstimate& x, const Vec4& extra);
  /// The output for a refused (non-finite) input: counts it, zero force, no state change (a
  /// pending increment waits for the next valid step).
  ControlOutput reject_input();
  /// Records the applied force of the last step for anti-windup. Returns false, counting a
  /// rejection, when the force is non-finite or no step has run; returns false silently after
  /// a refused step (nothing to guard).
  bool report_applied(const Vec4& applied_force);
  void reset();

  const Gsta& gsta() const { return gsta_; }
  const ControllerStats& stats() const { return stats_; }

 private:
  Vec4 gamma_ = Vec4::Ones();
  Vec4 mass_ = Vec4::Ones();
  Vec4 force_limit_ = Vec4::Zero();
  Gsta gsta_{};
  WindupGuard windup_{};
  Vec4 pending_d_lambda_ = Vec4::Zero();
  Mat4 pending_j_ = Mat4::Identity();
  Mat4 pending_j_inv_ = Mat4::Identity();
  bool has_pending_ = false;
  bool has_step_ = false;
  bool last_step_valid_ = false;
  ControllerStats stats_{};

  void begin();
};

/// eq 31: the oracle. Uses cfg.model (true M and G, including W).
class FullModelGstaController {
 public:
  explicit FullModelGstaController(const ControllerConfig& cfg);
  ControlOutput update(const ReferenceSample& ref, const StateEstimate& x);
  void report_applied(const Vec4& applied_force) { core_.report_applied(applied_force); }
  void reset() { core_.reset(); }
  const GstaCore& core() const { return core_; }

 private:
  VehicleParams model_{};
  GstaCore core_{};
};

/// eq 35: no hydrodynamic model, F = Mhat J^-1 a. The paper's nominal law has Mhat =
/// nominal_mass(cfg) (cfg.mhat, or Mbar); "GSTA, known inertia" is the same law given the model's
/// M (mass_diagonal(cfg.model)).
class NominalGstaController {
 public:
  explicit NominalGstaController(const ControllerConfig& cfg);
  /// The same law with an explicit mass diagonal (precondition: all > 0).
  NominalGstaController(const ControllerConfig& cfg, const Vec4& mass);
  ControlOutput update(const ReferenceSample& ref, const StateEstimate& x);
  void report_applied(const Vec4& applied_force) { core_.report_applied(applied_force); }
  void reset() { core_.reset(); }
  const GstaCore& core() const { return core_; }

 private:
  GstaCore core_{};
};

/// eq 46: GSTA with the time-delay estimate Delta Hhat added.
class GstaTdeController {
 public:
  explicit GstaTdeController(const ControllerConfig& cfg);
  ControlOutput update(const ReferenceSample& ref, const StateEstimate& x);
  void report_applied(const Vec4& applied_force);
  /// Replaces the force the TDE history holds for the latest period (finite forces only).
  void report_delivered(const Vec4& delivered_force) {
    if (delivered_force.allFinite()) {
      tde_.set_last_force(delivered_force);
    }
  }
  void reset();
  const GstaCore& core() const { return core_; }
  const TimeDelayEstimator& tde() const { return tde_; }

 private:
  Vec4 delta_ = Vec4::Zero();
  GstaCore core_{};
  TimeDelayEstimator tde_{};
};

/// The mass diagonal the nominal law uses: cfg.mhat, or cfg.mbar when mhat is all zero.
Vec4 nominal_mass(const ControllerConfig& cfg);

}  // namespace auv::control
