// auv-sim: the host plant simulator's command line. Subcommands: run (run_command.hpp) and sweep
// (sweep_command.hpp), sim_host's, and, when sim_host/can_node/ is built, can
// (auv/sitl/can_command.hpp), which runs the firmware in this process. The executable is built in
// sitl/ because of that last one; sim_host/ itself never links the firmware.
#include <CLI/CLI.hpp>

#include "auv/hal/cli.hpp"
#include "run_command.hpp"
#include "sweep_command.hpp"
#ifdef AUV_SIM_HAVE_CAN_NODE
#include "auv/sitl/can_command.hpp"
#endif

int main(int argc, char** argv) {
  CLI::App app{"auv-sim: host plant simulator for the AUV GSTA+TDE controller"};
  app.require_subcommand(1);
  int exit_code = 0;
  auv::sim::app::add_run_command(app, &exit_code);
  auv::sim::app::add_sweep_command(app, &exit_code);
#ifdef AUV_SIM_HAVE_CAN_NODE
  auv::sitl::add_can_command(app, &exit_code);
#endif
  // The subcommand runs inside parse (its callback); an exception escaping it exits 1.
  if (const int rc = auv::hal::parse_command_line(app, argc, argv); rc != auv::hal::kContinue) {
    return rc;
  }
  return exit_code;
}
