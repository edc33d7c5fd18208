// TrackingController: the one facade firmware and simulator use. Holds the controller chosen by
// ControllerConfig::kind by value (no heap); see controller.hpp for the contract of update().
#pragma once

#include "auv/control/controller.hpp"

namespace auv::control {

class TrackingController {
 public:
  /// Precondition: validate(cfg) == ConfigError::kOk.
  explicit TrackingController(const ControllerConfig& cfg);

  /// One sampling period. Allocation-free, never throws.
  ControlOutput update(const ReferenceSample& ref, const StateEstimate& x);
  /// The force the actuators produced for the last update() (after saturation).
  void report_applied(const Vec4& applied_force);
  /// Clears integrators and history (e.g. on arming).
  void reset();
  ControllerKind kind() const;
  const ControllerConfig& config() const;

 private:
  // Implementation detail owned by control/: a std::variant of the four concrete controllers.
};

}  // namespace auv::control
