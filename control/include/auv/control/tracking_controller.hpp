// TrackingController: the one facade firmware and simulator use. Holds the controller chosen by
// ControllerConfig::kind by value in a std::variant (no heap); see controller.hpp for the
// contract of update().
#pragma once

#include <variant>

#include "auv/control/controller.hpp"
#include "auv/control/gsta_controllers.hpp"
#include "auv/control/pid.hpp"
#include "auv/control/tdc.hpp"

namespace auv::control {

class TrackingController {
 public:
  /// Precondition: validate(cfg) == ConfigError::kOk. If it is not, the controller is inert:
  /// every update() returns valid == false with zero force and counts invalid_config_steps.
  explicit TrackingController(const ControllerConfig& cfg);

  /// One sampling period. Allocation-free, never throws.
  ControlOutput update(const ReferenceSample& ref, const StateEstimate& x);
  /// The force the actuators produced for the last update() (after saturation). A non-finite
  /// force, or a call before any update(), is refused and counted (stats().rejected_applied).
  void report_applied(const Vec4& applied_force);
  /// The mean force the actuators deliver over the period that started at the last update()
  /// (e.g. after the thrusters' lag), when the caller models it. Only the TDE uses it, as the
  /// force its history pairs with that period's acceleration; anti-windup keeps the force of
  /// report_applied(). Call after report_applied(). A non-finite force is ignored.
  void report_delivered(const Vec4& delivered_force);
  /// Clears integrators and history (e.g. on arming). Counters are kept.
  void reset();
  ControllerKind kind() const;
  const ControllerConfig& config() const;
  /// kOk, or why the config given to the constructor was refused.
  ConfigError config_error() const { return config_error_; }
  /// Rejection counters since construction.
  ControllerStats stats() const;
  /// GSTA integral state lambda (zero for PID and TDC), inertial frame, for telemetry and tests.
  Vec4 gsta_lambda() const;
  /// PID integral state (zero for the GSTA laws), m s (rad s), for telemetry and tests.
  Vec4 pid_integral() const;

 private:
  using Law = std::variant<std::monostate, FullModelGstaController, NominalGstaController,
                           GstaTdeController, PidController, TdcController>;

  ControllerConfig config_;
  ConfigError config_error_ = ConfigError::kOk;
  std::uint32_t invalid_config_steps_ = 0;
  Law law_;
};

}  // namespace auv::control
