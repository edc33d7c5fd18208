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
// library hal/include/auv/hal/topside_console.hpp, unit-tested on a virtual bus; this file is
// the command line and the SocketCAN bus (docs/hal.md, "auv-topside").
//   - Exit status: 0 accepted / done; 1 refused, no reply within --timeout-s, no
//     ControllerStatus, or a bus error; 2 bad usage or input (including every CLI parse error).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "auv/hal/authority.hpp"
#include "auv/hal/cli.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/socketcan_bus.hpp"
#include "auv/hal/time.hpp"
#include "auv/hal/topside_console.hpp"

namespace {
using namespace auv::hal;
using namespace auv::hal::topside;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

enum class Exit : int { kOk = 0, kFailed = 1, kUsage = 2 };

std::string wall_clock() {
  const std::time_t wall = std::time(nullptr);
  char clock[16];
  std::strftime(clock, sizeof(clock), "%H:%M:%S", std::localtime(&wall));
  return clock;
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
  ConsoleOptions opt;
  std::string interface = "can0";
  bool json = false;
  std::string controller_text;
  int trajectory = 0;
  double watch_period_s = 0.5;
  std::uint64_t watch_count = 0;
  double watch_duration_s = 0.0;
  double status_listen_s = 1.2;
  bool watch_once = false;
  bool no_ansi = false;
  app.add_option("-i,--interface", interface, "SocketCAN interface")->capture_default_str();
  app.add_option("-t,--timeout-s", opt.timeout_s,
                 "how long a command waits for auv-fw's CommandReply (after the console's "
                 "listen: 0.3 s, arm up to 2 s)")
      ->check(CLI::Range(0.01, 3600.0))
      ->capture_default_str();
  app.add_flag("--json", json, "machine-readable output: one JSON object per line");
  std::string key_file;
  app.add_option("--key-file", key_file,
                 "authenticated mode: file holding auv-fw's [authority] mac_key (32 hex digits)");
  app.fallthrough();
  CLI::App* arm = app.add_subcommand("arm", "arm: wait for mode armed_hold");
  CLI::App* disarm = app.add_subcommand("disarm", "disarm: wait for mode disarmed");
  CLI::App* select = app.add_subcommand(
      "select",
      "select a controller (while disarmed): full_model, nominal_gsta, gsta_tde, pid, "
      "gsta_known_inertia, tdc");
  select->add_option("controller", controller_text, "controller name or id 0..5")->required();
  CLI::App* start = app.add_subcommand("start", "start the trajectory (armed): wait for tracking");
  start->add_option("--trajectory", trajectory, "trajectory id (auv-fw knows 0)")
      ->check(CLI::Range(0, 255))
      ->capture_default_str();
  CLI::App* hold = app.add_subcommand("hold", "hold the current pose (armed): wait for armed_hold");
  CLI::App* status = app.add_subcommand("status", "print one status snapshot and exit");
  status
      ->add_option("--listen-s", status_listen_s,
                   "listen this long before printing (heartbeats and LoopTiming are 1 Hz)")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  CLI::App* watch = app.add_subcommand("watch", "live status, refreshed in place (^C quits)");
  watch->add_option("--period-s", watch_period_s, "refresh period")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  watch->add_option("-n,--count", watch_count, "stop after this many refreshes (0 = until ^C)")
      ->check(CLI::NonNegativeNumber);
  watch->add_option("--duration-s", watch_duration_s, "stop after this long (0 = until ^C)")
      ->check(CLI::Range(0.0, 1e6));
  watch->add_flag("--once", watch_once, "one refresh, then exit (same as --count 1)");
  watch->add_flag("--no-ansi", no_ansi, "never redraw in place (default when not a terminal)");
  for (CLI::App* sub : {arm, disarm, select, start, hold, status, watch}) {
    sub->fallthrough();
  }
  if (const int rc = auv::hal::parse_command_line(app, argc, argv); rc != auv::hal::kContinue) {
    return rc;
  }
  if (!key_file.empty()) {
    std::FILE* f = std::fopen(key_file.c_str(), "r");
    std::string text;
    if (f != nullptr) {
      char buf[128];
      const std::size_t n = std::fread(buf, 1, sizeof(buf), f);
      std::fclose(f);
      text.assign(buf, n);
    }
    while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back())) != 0) {
      text.pop_back();
    }
    opt.key = auth::parse_key_hex(text);
    if (f == nullptr || !opt.key) {
      std::fprintf(stderr, "auv-topside: --key-file %s: %s\n", key_file.c_str(),
                   f == nullptr ? std::strerror(errno)
                                : "must hold 32 hex digits (a 128-bit key) and nothing else");
      return static_cast<int>(Exit::kUsage);
    }
  }
  proto::ControllerId controller = 0;
  if (select->parsed() && !parse_controller(controller_text, controller)) {
    std::fprintf(stderr,
                 "auv-topside: unknown controller '%s' (full_model, nominal_gsta, gsta_tde, pid, "
                 "gsta_known_inertia, tdc or 0..5)\n",
                 controller_text.c_str());
    return static_cast<int>(Exit::kUsage);
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.interface = interface;
  std::string error;
  if (!bus.open(cfg, error)) {
    std::fprintf(stderr, "auv-topside: CAN interface %s: %s\n", interface.c_str(), error.c_str());
    return static_cast<int>(Exit::kFailed);
  }
  ConsoleIo io;
  io.bus = &bus;
  io.now_ns = [] { return monotonic_ns(); };
  io.wait = [&bus](int timeout_ms) { (void)bus.wait_readable(timeout_ms); };
  io.stop_requested = [] { return g_stop != 0; };
  io.interface = interface;
  Console console(io, opt);
  const std::int64_t t0 = console.start_ns();
  const std::int64_t deadline = t0 + static_cast<std::int64_t>(opt.timeout_s * 1e9);

  if (status->parsed() || watch->parsed()) {
    const bool ansi = watch->parsed() && !no_ansi && !json && ::isatty(STDOUT_FILENO) != 0;
    const std::uint64_t count = status->parsed() ? 1 : (watch_once ? 1 : watch_count);
    const double period_s = status->parsed() ? status_listen_s : watch_period_s;
    const std::int64_t end_ns = watch->parsed() && watch_duration_s > 0.0
                                    ? t0 + static_cast<std::int64_t>(watch_duration_s * 1e9)
                                    : 0;
    if (!console.wait_first_status(deadline, error)) {
      std::fprintf(stderr, "auv-topside: %s\n", error.c_str());
      return static_cast<int>(Exit::kFailed);
    }
    std::uint64_t shown = 0;
    // The first snapshot waits for the 1 Hz messages (heartbeats, LoopTiming) too.
    constexpr double kFirstSnapshot_s = 1.1;
    std::int64_t next_ns =
        monotonic_ns() + static_cast<std::int64_t>(std::max(period_s, kFirstSnapshot_s) * 1e9);
    if (ansi) {
      std::fputs("\x1b[2J", stdout);
    }
    while (g_stop == 0 && (count == 0 || shown < count) &&
           (end_ns == 0 || monotonic_ns() < end_ns)) {
      if (!console.pump(20)) {
        std::fprintf(stderr, "auv-topside: %s\n", console.send_error().c_str());
        return static_cast<int>(Exit::kFailed);
      }
      if (monotonic_ns() < next_ns) {
        continue;
      }
      next_ns += static_cast<std::int64_t>(period_s * 1e9);
      ++shown;
      if (json) {
        std::printf("%s\n", status_json(console).c_str());
      } else {
        const std::vector<std::string> lines = status_screen(console, wall_clock());
        if (ansi) {
          std::fputs("\x1b[H", stdout);
          for (const std::string& line : lines) {
            std::printf("%s\x1b[K\n", line.c_str());
          }
          std::fputs("\x1b[J", stdout);
        } else {
          if (shown > 1) {
            std::puts("");
          }
          for (const std::string& line : lines) {
            std::puts(line.c_str());
          }
        }
      }
      std::fflush(stdout);
    }
    return static_cast<int>(Exit::kOk);
  }

  if (!console.wait_first_status(deadline, error)) {
    std::fprintf(stderr, "auv-topside: %s\n", error.c_str());
    return static_cast<int>(Exit::kFailed);
  }
  if (opt.key && !console.wait_firmware_time(deadline)) {
    std::fprintf(stderr,
                 "auv-topside: no two consecutive TimeSync frames (0x011) from auv-fw on %s within "
                 "%g s: an authenticated command needs the firmware's time for its freshness\n",
                 interface.c_str(), opt.timeout_s);
    return static_cast<int>(Exit::kFailed);
  }
  CommandRequest req;
  if (arm->parsed()) {
    req.name = CommandName::kArm;
  } else if (disarm->parsed()) {
    req.name = CommandName::kDisarm;
  } else if (select->parsed()) {
    req.name = CommandName::kSelect;
    req.controller = controller;
  } else if (start->parsed()) {
    req.name = CommandName::kStart;
    req.trajectory = static_cast<std::uint8_t>(trajectory);
  } else {
    req.name = CommandName::kHold;
  }
  const CommandRun run = run_command(console, req, deadline);
  const CommandReport report = report_command(console, run, json);
  std::fputs(report.stderr_text.c_str(), stderr);
  std::fputs(report.stdout_text.c_str(), stdout);
  std::fflush(stdout);
  return report.exit_code;
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-topside: internal error: %s\n", e.what());
  return auv::hal::kExitFailure;
} catch (...) {
  std::fputs("auv-topside: internal error: unknown exception\n", stderr);
  return auv::hal::kExitFailure;
}
