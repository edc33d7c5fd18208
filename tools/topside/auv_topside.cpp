// auv-topside: the bench operator's console on a SocketCAN bus. Sends the operator commands
// (arm, disarm, select CONTROLLER, start, hold), reads each one's result from the firmware's
// CommandReply, and shows the vehicle's live status (status, watch).
//
//   auv-topside --interface can0 arm
//   auv-topside --interface can0 select gsta_tde
//   auv-topside --interface can0 watch            (one screen, refreshed in place, ^C quits)
//   auv-topside --interface vcan0 --json status   (one JSON object, for scripts)
//
// The console's logic (listen first, counters, heartbeat, command results, status views) is the
// library tools/topside/include/auv/topside/console.hpp, unit-tested on a virtual bus; this file is
// the command line and the SocketCAN bus (docs/hal.md, "auv-topside").
//   - Exit status: 0 accepted / done; 1 refused, no reply within --timeout-s, no
//     ControllerStatus, or a bus error; 2 bad usage or input (including every CLI parse error).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <string>

#include "auv/hal/cli.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/socketcan_bus.hpp"
#include "auv/topside/console.hpp"

namespace {
using namespace auv::hal;
using namespace auv::topside;

constexpr int kExitUsage = 2;  // bad usage or input (CLI parse errors exit 2 as well)

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

std::string wall_clock() {
  const std::time_t wall = std::time(nullptr);
  char clock[16];
  std::strftime(clock, sizeof(clock), "%H:%M:%S", std::localtime(&wall));
  return clock;
}

/// Everything the command line sets, and which subcommand it named.
struct Args {
  ConsoleOptions console;
  std::string interface = "can0";
  std::string key_file;
  bool json = false;
  std::string controller_text;
  int trajectory = 0;
  ViewOptions watch;
  double status_listen_s = 1.2;
  bool watch_once = false;
  bool no_ansi = false;
  CLI::App* arm = nullptr;
  CLI::App* disarm = nullptr;
  CLI::App* select = nullptr;
  CLI::App* start = nullptr;
  CLI::App* hold = nullptr;
  CLI::App* status = nullptr;
  CLI::App* watch_cmd = nullptr;
};

void add_views(CLI::App& app, Args& a) {
  a.status = app.add_subcommand("status", "print one status snapshot and exit");
  a.status
      ->add_option("--listen-s", a.status_listen_s,
                   "listen this long before printing (heartbeats and LoopTiming are 1 Hz)")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  a.watch_cmd = app.add_subcommand("watch", "live status, refreshed in place (^C quits)");
  a.watch_cmd->add_option("--period-s", a.watch.period_s, "refresh period")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  a.watch_cmd
      ->add_option("-n,--count", a.watch.count, "stop after this many refreshes (0 = until ^C)")
      ->check(CLI::NonNegativeNumber);
  a.watch_cmd->add_option("--duration-s", a.watch.duration_s, "stop after this long (0 = until ^C)")
      ->check(CLI::Range(0.0, 1e6));
  a.watch_cmd->add_flag("--once", a.watch_once, "one refresh, then exit (same as --count 1)");
  a.watch_cmd->add_flag("--no-ansi", a.no_ansi,
                        "never redraw in place (default when not a terminal)");
}

void add_commands(CLI::App& app, Args& a) {
  app.add_option("-i,--interface", a.interface, "SocketCAN interface")->capture_default_str();
  app.add_option("-t,--timeout-s", a.console.timeout_s,
                 "how long a command waits for auv-fw's CommandReply (after the console's "
                 "listen: 0.3 s, arm up to 2 s)")
      ->check(CLI::Range(0.01, 3600.0))
      ->capture_default_str();
  app.add_flag("--json", a.json, "machine-readable output: one JSON object per line");
  app.add_option("--key-file", a.key_file,
                 "authenticated mode: file holding auv-fw's [authority] mac_key (32 hex digits)");
  app.fallthrough();
  a.arm = app.add_subcommand("arm", "arm: wait for mode armed_hold");
  a.disarm = app.add_subcommand("disarm", "disarm: wait for mode disarmed");
  a.select = app.add_subcommand(
      "select",
      "select a controller (while disarmed): full_model, nominal_gsta, gsta_tde, pid, "
      "gsta_known_inertia, tdc");
  a.select->add_option("controller", a.controller_text, "controller name or id 0..5")->required();
  a.start = app.add_subcommand("start", "start the trajectory (armed): wait for tracking");
  a.start->add_option("--trajectory", a.trajectory, "trajectory id (auv-fw knows 0)")
      ->check(CLI::Range(0, 255))
      ->capture_default_str();
  a.hold = app.add_subcommand("hold", "hold the current pose (armed): wait for armed_hold");
  add_views(app, a);
  for (CLI::App* sub : {a.arm, a.disarm, a.select, a.start, a.hold, a.status, a.watch_cmd}) {
    sub->fallthrough();
  }
}

/// The command the parsed subcommand names; false (with a message) for an unknown controller.
bool command_request(const Args& a, CommandRequest& req) {
  req.name = a.arm->parsed()      ? CommandName::kArm
             : a.disarm->parsed() ? CommandName::kDisarm
             : a.select->parsed() ? CommandName::kSelect
             : a.start->parsed()  ? CommandName::kStart
                                  : CommandName::kHold;
  req.trajectory = static_cast<std::uint8_t>(a.trajectory);
  if (a.select->parsed() && !parse_controller(a.controller_text, req.controller)) {
    std::fprintf(stderr,
                 "auv-topside: unknown controller '%s' (full_model, nominal_gsta, gsta_tde, pid, "
                 "gsta_known_inertia, tdc or 0..5)\n",
                 a.controller_text.c_str());
    return false;
  }
  return true;
}

}  // namespace

// A function-try-block: an exception escaping the tool (std::bad_alloc, ...) exits 1 with a
// message, as auv::hal::parse_command_line() does for one escaping a subcommand (hal/cli.hpp).
int main(int argc, char** argv) try {
  CLI::App app{
      "auv-topside: operator console for auv-fw on a SocketCAN bus (arm, disarm, select, "
      "start, hold, status, watch). Exit: 0 ok, 1 refused / no acknowledgement / bus "
      "error, 2 bad usage."};
  app.require_subcommand(1);
  Args a;
  add_commands(app, a);
  if (const int rc = parse_command_line(app, argc, argv); rc != kContinue) {
    return rc;
  }
  std::string error;
  if (!a.key_file.empty()) {
    a.console.key = read_key_file(a.key_file, error);
    if (!a.console.key) {
      std::fprintf(stderr, "auv-topside: %s\n", error.c_str());
      return kExitUsage;
    }
  }
  CommandRequest req;
  const bool view = a.status->parsed() || a.watch_cmd->parsed();
  if (!view && !command_request(a, req)) {
    return kExitUsage;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.interface = a.interface;
  if (!bus.open(cfg, error)) {
    std::fprintf(stderr, "auv-topside: CAN interface %s: %s\n", a.interface.c_str(), error.c_str());
    return kExitFailure;
  }
  ConsoleIo io{&bus, [] { return monotonic_ns(); },
               [&bus](int timeout_ms) { (void)bus.wait_readable(timeout_ms); },
               [] { return g_stop != 0; }, a.interface};
  Console console(io, a.console);
  if (!view) {
    return run_operator_command(console, req, a.json, stdout, stderr);
  }
  ViewOptions v = a.watch;
  v.json = a.json;
  v.ansi = a.watch_cmd->parsed() && !a.no_ansi && !a.json && ::isatty(STDOUT_FILENO) != 0;
  if (a.status->parsed()) {
    v = ViewOptions{a.json, false, 1, a.status_listen_s, 0.0};
  } else if (a.watch_once) {
    v.count = 1;
  }
  return run_view(console, v, wall_clock, stdout, stderr);
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-topside: internal error: %s\n", e.what());
  return kExitFailure;
} catch (...) {
  std::fputs("auv-topside: internal error: unknown exception\n", stderr);
  return kExitFailure;
}
