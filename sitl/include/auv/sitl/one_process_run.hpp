// The one-process software-in-the-loop run: the simulator's CAN node (sim_host/can_node) and the
// firmware's FirmwareLoop on one in-process virtual bus, in lock-step. Only frames cross between
// them, as on the vehicle; the firmware's state estimate of each step is recorded beside the truth
// (it is not on the wire). Host code.
#pragma once

#include "auv/firmware/config.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sitl {

/// Runs `scenario` with the firmware inside this process on the virtual bus, in lock-step; the
/// plant's thrusters are fw.allocation (the vehicle description the firmware read). The
/// firmware's period must equal the scenario's Ts; its trajectory is replaced by the scenario's.
/// options.interface and options.realtime are not used (always virtual, lock-step).
sim::can_node::CanRunResult run_one_process(const sim::ScenarioConfig& scenario,
                                            const sim::can_node::NodeConfig& node,
                                            firmware::FirmwareConfig fw,
                                            const sim::can_node::CanRunOptions& options);

}  // namespace auv::sitl
