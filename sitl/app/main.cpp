// auv-sim: the host plant simulator's command line. Subcommands: run (run_command.hpp) and sweep
// (sweep_command.hpp), sim_host's, and, when sim_host/can_node/ is built, can
// (auv/sitl/can_command.hpp), which runs the firmware in this process, and sweep's CAN runner
// (auv/sitl/can_case.hpp), handed to the sweep command. The executable is built in sitl/ because
// of those; sim_host/ itself never links the firmware.
#include <CLI/CLI.hpp>
#include <memory>

#include "auv/hal/cli.hpp"
#include "run_command.hpp"
#include "sweep_command.hpp"
#ifdef AUV_SIM_HAVE_CAN_NODE
#include "auv/sitl/can_case.hpp"
#include "auv/sitl/can_command.hpp"
#endif

// A function-try-block: an exception escaping the tool (std::bad_alloc, ...) exits 1 with a
// message, as auv::hal::parse_command_line() does for one escaping a subcommand (hal/cli.hpp).
int main(int argc, char** argv) try {
  CLI::App app{"auv-sim: host plant simulator for the AUV GSTA+TDE controller"};
  app.require_subcommand(1);
  int exit_code = 0;
  auv::sim::app::add_run_command(app, &exit_code);
#ifdef AUV_SIM_HAVE_CAN_NODE
  // sweep's runner = "can": sitl/'s one-process CAN run, injected (sim_host never links firmware).
  const std::unique_ptr<auv::sim::CanCaseRunner> can_runner = auv::sitl::make_can_case_runner();
  auv::sim::app::add_sweep_command(app, &exit_code, can_runner.get());
#else
  auv::sim::app::add_sweep_command(app, &exit_code);
#endif
#ifdef AUV_SIM_HAVE_CAN_NODE
  auv::sitl::add_can_command(app, &exit_code);
#endif
  // The subcommand runs inside parse (its callback); an exception escaping it exits 1.
  if (const int rc = auv::hal::parse_command_line(app, argc, argv); rc != auv::hal::kContinue) {
    return rc;
  }
  return exit_code;
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-sim: internal error: %s\n", e.what());
  return auv::hal::kExitFailure;
} catch (...) {
  std::fputs("auv-sim: internal error: unknown exception\n", stderr);
  return auv::hal::kExitFailure;
}
