// `auv-sim can`: the plant as a CAN node against the firmware, in this process over the virtual
// bus (the one-process SITL run, one_process_run.hpp) or against auv-fw in another process on a
// SocketCAN interface (sim_host's run_socketcan()). It also prints the direct lock-step loop with
// the auv-fw config's controller (what the sensors and the CAN path cost) and the reference
// feasibility with its thrusters. Registered like every auv-sim subcommand.
#pragma once

#include <CLI/CLI.hpp>

namespace auv::sitl {

/// Adds the `can` subcommand. Exit code via *exit_code: 0 ok, 1 run-time failure (CAN
/// interface, no answer from auv-fw, unwritable output), 2 bad input (files, options).
void add_can_command(CLI::App& app, int* exit_code);

}  // namespace auv::sitl
