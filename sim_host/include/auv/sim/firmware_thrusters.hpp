// The bridge from an auv-fw configuration to the simulator's analyses: the thrusters exactly as
// the firmware allocates to them (firmware::ThrustAllocator built from [allocation] and
// [[thrusters]], its pseudo-inverse and limits), and the direct lock-step loop run with the
// firmware's controller settings. Library auv_sim_firmware (links auv_sim and auv_firmware; the
// rest of auv_sim stays free of firmware/). Host code.
#pragma once

#include <string>

#include "auv/firmware/config.hpp"
#include "auv/sim/feasibility.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim {

/// The allocation's unconstrained map and limits. Precondition: `fw` came from
/// firmware::load_config()/parse_config() (so its geometry is valid). `source` names it in output.
ThrusterSet thruster_set(const firmware::FirmwareConfig& fw, const std::string& source);

/// The direct lock-step loop (ideal measurement, no CAN, no thrusters) of `scenario` with the
/// firmware's controller: kind, gains, h, Delta and model of fw.controller, dt_s = the scenario's
/// Ts. Returns the metrics of that one run; `error` set (and an empty result) when the
/// controller config is refused by control::validate().
struct DirectLoopResult {
  bool ok = false;
  std::string error;
  ControllerMetrics metrics{};
};
DirectLoopResult run_direct_loop(const ScenarioConfig& scenario,
                                 const firmware::FirmwareConfig& fw);

}  // namespace auv::sim
