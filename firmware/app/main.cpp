// auv-fw: the vehicle firmware. Loads and checks the config, opens the CAN interface and runs
// CanAdapter in real time (default) or lock-step (--lockstep: one step per Sync frame).
// Exit codes: 0 normal stop (signal, --duration-s, lock-step idle), 1 run-time failure (CAN
// interface, log file), 2 bad command line or config.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/firmware/drivers/lockstep.hpp"
#include "auv/firmware/drivers/realtime.hpp"
#include "auv/firmware/report/summary.hpp"
#include "auv/hal/candump_log.hpp"
#include "auv/hal/cli.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/log_thread.hpp"
#include "auv/hal/socketcan_bus.hpp"

namespace {

std::atomic<bool> g_stop{false};

extern "C" void on_signal(int) {
  g_stop.store(true);
}

struct FwOptions {
  std::string config_path = AUV_FW_DEFAULT_CONFIG;
  std::string can_override;
  std::string log_path;
  bool lockstep = false;
  double duration_s = 0.0;
  double idle_timeout_s = 5.0;
};

/// The command line into `opt`; kContinue, or the exit code (--help 0, a usage error 2).
int parse_options(int argc, char** argv, FwOptions& opt) {
  CLI::App app{"auv-fw: GSTA+TDE trajectory-tracking firmware for a hovering AUV"};
  app.add_option("--config", opt.config_path, "configuration file (TOML)")->capture_default_str();
  app.add_option("--can", opt.can_override, "SocketCAN interface, overrides can.interface");
  app.add_flag("--lockstep", opt.lockstep, "run one step per Sync frame instead of real time");
  app.add_option("--log", opt.log_path,
                 "write every frame sent and received to a candump log, in time order (name it "
                 "*.log: python-can reads candump files by that suffix)");
  app.add_option("--duration-s", opt.duration_s,
                 "real time: stop after this many seconds (0 = run)")
      ->check(CLI::Range(0.0, 1.0e7));
  app.add_option("--idle-timeout-s", opt.idle_timeout_s,
                 "lock-step: stop when no Sync arrived for this long")
      ->check(CLI::Range(0.001, 1.0e7))
      ->capture_default_str();
  return auv::hal::parse_command_line(app, argc, argv);
}

/// A real bus (a bench or the vehicle) runs with the MAC on (docs/protocol.md, "Residual rate
/// of the link check"): say so when it does not.
void warn_if_plain_on_real_bus(const auv::firmware::FirmwareConfig& cfg, const std::string& iface) {
  if (!cfg.authority.authenticated && iface.rfind("vcan", 0) != 0) {
    std::fprintf(stderr,
                 "auv-fw: WARNING: plain mode on %s (no [authority] mac_key): a random frame that "
                 "passes the CRC-8 starts, holds or stops the trajectory about 450 times an hour "
                 "per flooded Command ID at this bus's real load; set the bench key "
                 "(docs/deploy.md, section 3)\n",
                 iface.c_str());
  }
}

/// --log: the loop's LoggingCanBus only pushes records into the FrameLog's ring (each frame
/// stamped with its own time); the log thread writes them.
struct FrameLogging {
  auv::hal::CandumpWriter writer;
  std::unique_ptr<auv::hal::FrameLog> log;
  std::unique_ptr<auv::hal::LoggingCanBus> bus;

  bool open(const std::string& path, const std::string& iface, double period_ms,
            auv::hal::CanBus& socket_bus, std::string& error) {
    if (!writer.open(path, error)) {
      return false;
    }
    log = std::make_unique<auv::hal::FrameLog>(writer, iface);
    // Two periods: a received frame is handed over at most one period after its kernel time.
    log->set_reorder_window_ns(static_cast<std::int64_t>(2.0 * period_ms * 1e6));
    bus = std::make_unique<auv::hal::LoggingCanBus>(
        socket_bus, *log, auv::hal::realtime_ns() - auv::hal::monotonic_ns(),
        auv::hal::TxStamp::kClock);
    return true;
  }
};

/// One step per Sync (lockstep.hpp), its compute time into the statistics and telemetry, until
/// a signal or no Sync for idle_timeout_s.
auv::firmware::StopReason run_lockstep(auv::firmware::CanAdapter& loop,
                                       auv::hal::SocketCanBus& socket_bus, double idle_timeout_s,
                                       auv::firmware::TimingAccumulator& acc) {
  auv::firmware::LockstepDriver driver(loop, &acc);
  auv::firmware::TimeNs last_sync = auv::hal::monotonic_ns();
  auv::firmware::TimeNs last_announce = last_sync;
  while (!g_stop.load()) {
    const auv::firmware::LockstepResult r = driver.poll_and_step();
    if (r.stepped) {
      last_sync = auv::hal::monotonic_ns();
      continue;
    }
    if (r.frames == 0) {
      const auv::firmware::TimeNs now = auv::hal::monotonic_ns();
      if (static_cast<double>(now - last_sync) * 1e-9 > idle_timeout_s) {
        return auv::firmware::StopReason::kIdle;
      }
      // Until the first Sync, repeat the boot heartbeat so a simulator started later sees it.
      if (loop.counters().steps == 0 && now - last_announce > 200'000'000) {
        loop.announce();
        last_announce = now;
      }
      (void)socket_bus.wait_readable(100);
    }
  }
  return auv::firmware::StopReason::kSignal;
}

/// The real-time loop after the real-time set-up, until a signal or --duration-s.
auv::firmware::StopReason run_real_time(auv::firmware::CanAdapter& loop,
                                        const auv::firmware::FirmwareConfig& cfg,
                                        const std::string& iface, double duration_s,
                                        auv::firmware::TimingAccumulator& acc) {
  const auv::firmware::RealtimeSetup rt = auv::firmware::setup_realtime(cfg.realtime, stderr);
  std::printf("auv-fw: real time on %s, period %.1f ms (mlockall %s, SCHED_FIFO %s, affinity %s)\n",
              iface.c_str(), cfg.loop.period_ms, rt.memory_locked ? "on" : "off",
              rt.sched_fifo ? "on" : "off", rt.affinity ? "on" : "off");
  std::fflush(stdout);
  const auto period_ns = static_cast<auv::firmware::TimeNs>(cfg.loop.period_ms * 1e6);
  const auto max_steps =
      duration_s > 0.0 ? static_cast<std::uint64_t>(duration_s * 1e3 / cfg.loop.period_ms) : 0U;
  auv::firmware::run_realtime(loop, period_ns, g_stop, max_steps, acc);
  return g_stop.load() ? auv::firmware::StopReason::kSignal : auv::firmware::StopReason::kDuration;
}

/// The run's summary, and with --log the log's; 1 when the log had write errors.
int print_summaries(const auv::firmware::CanAdapter& loop,
                    const auv::firmware::TimingAccumulator& acc, FrameLogging& logging,
                    const std::string& log_path) {
  auv::firmware::print_summary(stdout, loop, acc.stats(), &acc.compute_histogram());
  if (logging.log) {
    auv::firmware::print_log_summary(stdout, *logging.log, logging.writer);
    logging.writer.close();
    if (logging.writer.write_errors() > 0) {
      std::fprintf(stderr, "auv-fw: log %s: %llu write errors\n", log_path.c_str(),
                   static_cast<unsigned long long>(logging.writer.write_errors()));
      return 1;
    }
  }
  return 0;
}

}  // namespace

// A function-try-block: an exception escaping the tool (std::bad_alloc, ...) exits 1 with a
// message, as auv::hal::parse_command_line() does for one escaping a subcommand (hal/cli.hpp).
int main(int argc, char** argv) try {
  FwOptions opt;
  if (const int rc = parse_options(argc, argv, opt); rc != auv::hal::kContinue) {
    return rc;
  }

  auv::firmware::FirmwareConfig cfg;
  std::string error;
  if (!auv::firmware::load_config(opt.config_path, cfg, error)) {
    std::fprintf(stderr, "auv-fw: %s\n", error.c_str());
    return 2;
  }
  const std::string iface = opt.can_override.empty() ? cfg.can.interface : opt.can_override;
  if (iface == "virtual") {
    std::fprintf(
        stderr,
        "auv-fw: can.interface \"virtual\" is the in-process bus: run the firmware and the "
        "simulator in one process with `auv-sim can`, or give --can vcan0\n");
    return 2;
  }

  auv::hal::SocketCanConfig can_cfg;
  can_cfg.interface = iface;
  can_cfg.accept_ids = auv::firmware::firmware_rx_ids();
  auv::hal::SocketCanBus socket_bus;
  if (!socket_bus.open(can_cfg, error)) {
    std::fprintf(stderr, "auv-fw: CAN interface %s: %s\n", iface.c_str(), error.c_str());
    return 1;
  }
  warn_if_plain_on_real_bus(cfg, iface);
  FrameLogging logging;
  if (!opt.log_path.empty() &&
      !logging.open(opt.log_path, iface, cfg.loop.period_ms, socket_bus, error)) {
    std::fprintf(stderr, "auv-fw: log %s: %s\n", opt.log_path.c_str(), error.c_str());
    return 1;
  }
  auv::hal::CanBus& bus = logging.bus ? static_cast<auv::hal::CanBus&>(*logging.bus)
                                      : static_cast<auv::hal::CanBus&>(socket_bus);

  auv::firmware::CanAdapter loop(cfg, bus);
  // One log thread (hal/log_thread.hpp) drains every ring the loop fills: mode changes, failsafe
  // causes and refused-input summaries to stderr (loop_events.hpp), and with --log the frame log.
  // Started before the real-time set-up, so it stays SCHED_OTHER on any CPU.
  auv::hal::LogThread log_thread;
  log_thread.add_drain([&loop] { (void)auv::firmware::drain_events(loop.events(), stderr); });
  if (logging.log) {
    log_thread.add_drain([&logging] { (void)logging.log->drain(); });
  }
  if (!log_thread.start(error)) {
    std::fprintf(stderr, "auv-fw: %s\n", error.c_str());
    return 1;
  }
  loop.announce();
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  auv::firmware::TimingAccumulator acc;
  auv::firmware::StopReason stop_reason = auv::firmware::StopReason::kSignal;
  if (opt.lockstep) {
    std::printf("auv-fw: lock-step on %s, one step per Sync\n", iface.c_str());
    std::fflush(stdout);
    stop_reason = run_lockstep(loop, socket_bus, opt.idle_timeout_s, acc);
  } else {
    stop_reason = run_real_time(loop, cfg, iface, opt.duration_s, acc);
  }
  // Thrusters off now, not after the ESCs' timeout: disarmed zero setpoints on every way out.
  loop.shutdown(stop_reason);
  // After the last frame and event: the log thread's final pass writes everything, then it exits.
  log_thread.stop();
  if (logging.log) {
    logging.log->finish();  // the records held for time order
  }
  return print_summaries(loop, acc, logging, opt.log_path);
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-fw: internal error: %s\n", e.what());
  return auv::hal::kExitFailure;
} catch (...) {
  std::fputs("auv-fw: internal error: unknown exception\n", stderr);
  return auv::hal::kExitFailure;
}
