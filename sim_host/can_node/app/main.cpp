// auv-sim-can: the `auv-sim can` subcommand as its own executable, usable until auv-sim
// registers add_can_command() itself. Same options and output.
#include <CLI/CLI.hpp>

#include "auv/sim/can_node/can_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"auv-sim-can: the AUV plant simulator as a CAN node"};
  app.require_subcommand(1);
  int exit_code = 0;
  auv::sim::app::add_can_command(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return exit_code;
}
