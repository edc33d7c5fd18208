// The simulator's analyses with the vehicle's own description: the thrusters exactly as the
// firmware allocates to them (vehicle::ThrustAllocator built from the [[thrusters]] of the
// vehicle description, its pseudo-inverse and limits), and the direct lock-step loop run with a
// given controller configuration (the one an auv-fw config holds, for the comparison `auv-sim can`
// prints). Part of auv_sim, which links vehicle/ and never firmware/. Host code.
#pragma once

#include <string>

#include "auv/control/controller.hpp"
#include "auv/sim/feasibility.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/vehicle/allocation.hpp"
#include "auv/vehicle/description.hpp"

namespace auv::sim {

/// The allocation's unconstrained map and limits. Precondition: vehicle::validate(geometry) ==
/// kOk (true of every geometry vehicle::read_thrusters() accepted). `names` label the thrusters
/// (an empty name becomes "thruster<i>"); `source` names the description in output.
ThrusterSet thruster_set(const vehicle::AllocationConfig& geometry,
                         const vehicle::ThrusterNames& names, const std::string& source);
inline ThrusterSet thruster_set(const vehicle::VehicleDescription& v, const std::string& source) {
  return thruster_set(v.allocation, v.thruster_names, source);
}

/// The direct lock-step loop (ideal measurement, no CAN, no thrusters) of `scenario` with
/// `controller`: its kind, gains, h, Delta and model, dt_s replaced by the scenario's Ts. Returns
/// the metrics of that one run; `error` set (and an empty result) when the controller config is
/// refused by control::validate().
struct DirectLoopResult {
  bool ok = false;
  std::string error;
  ControllerMetrics metrics{};
};
DirectLoopResult run_direct_loop(const ScenarioConfig& scenario,
                                 const control::ControllerConfig& controller);

/// The scenario the direct loop must run to be compared with a CAN run whose firmware started
/// the trajectory at simulation time trajectory_start_s: the same trajectory-time window (the
/// CAN run tracks for duration_s - trajectory_start_s, so that is the duration) and the
/// disturbance at the same trajectory time (start_s - trajectory_start_s, at least 0; its
/// sinusoids keep their own phase). trajectory_start_s <= 0 or NaN: the scenario unchanged.
ScenarioConfig direct_loop_window(const ScenarioConfig& scenario, double trajectory_start_s);

}  // namespace auv::sim
