// `auv-sim sweep`: a grid or random sample of scenario runs (auv/sim/sweep.hpp), in-process
// threads, resumable, or one case at a time (--case) from a job list (--emit-jobs) that GNU
// parallel or a Slurm job array runs.
#pragma once

#include <CLI/CLI.hpp>

#include "auv/sim/sweep.hpp"

namespace auv::sim::app {

/// Adds the `sweep` subcommand; its exit code goes to *exit_code (0 ok, 1 run-time failure,
/// 2 bad input: a bad spec, a case the scenario loader refuses, a bad option). `can` runs the
/// cases of runner = "can" specs (sitl/'s runner; not owned, must outlive the parse); nullptr:
/// such specs are refused.
void add_sweep_command(CLI::App& app, int* exit_code, const CanCaseRunner* can = nullptr);

}  // namespace auv::sim::app
