// `auv-sim can`: the simulator over CAN. Registered like every auv-sim subcommand.
#pragma once

#include <CLI/CLI.hpp>

namespace auv::sim::app {

/// Adds the `can` subcommand. Exit code via *exit_code: 0 ok, 1 run-time failure (CAN
/// interface, no answer from auv-fw, unwritable output), 2 bad input (files, options).
void add_can_command(CLI::App& app, int* exit_code);

}  // namespace auv::sim::app
