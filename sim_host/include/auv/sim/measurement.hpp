// The measurement path: what the controller is given of the true plant state each period.
// Replaceable: the runner only sees MeasurementModel. The first implementation is the ideal
// sampled full state; a later model adds sensor rates, latency, noise and the CAN path.
#pragma once

#include "auv/control/types.hpp"
#include "auv/sim/plant.hpp"

namespace auv::sim {

class MeasurementModel {
 public:
  virtual ~MeasurementModel() = default;
  /// Called once before each run (per controller) so every run sees the same sensor history.
  virtual void reset() = 0;
  /// The estimate the controller gets at sampling instant t_s, given the true state then.
  virtual control::StateEstimate measure(double t_s, const PlantState& truth) = 0;
};

/// Full state sampled exactly at the sampling instant, no noise, no delay. Heading is wrapped to
/// (-pi, pi] as a heading sensor would report it.
class IdealMeasurement final : public MeasurementModel {
 public:
  void reset() override {}
  control::StateEstimate measure(double t_s, const PlantState& truth) override;
};

}  // namespace auv::sim
