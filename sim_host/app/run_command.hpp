// `auv-sim run`: one lock-step scenario run writing a results folder. Each auv-sim subcommand
// lives in its own add_*_command() so later ones (e.g. the CAN node) register the same way.
#pragma once

#include <CLI/CLI.hpp>

namespace auv::sim::app {

/// Adds the `run` subcommand to `app`. The callback stores its exit code in *exit_code
/// (0 ok, 1 run-time failure such as an unwritable folder or failed plotting, 2 bad input).
void add_run_command(CLI::App& app, int* exit_code);

}  // namespace auv::sim::app
