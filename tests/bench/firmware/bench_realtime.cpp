// bench_realtime: CanAdapter in real time (run_realtime, absolute deadlines) on this host,
// where the kernel has no CAN: the loop's bus is an in-process two-ring link
// (tests/firmware/realtime_feed.hpp) whose other end is a sensor thread sending every sensor and
// the simulator heartbeat each period, then arming and starting the trajectory; --log adds
// LoggingCanBus, the frame log ring and the LogThread exactly as auv-fw --log wires them.
// Prints auv-fw's summary (compute_us and compute_percentiles_us: per-period poll + step, from
// every period of the run) and the feeder's and the log's counters. Exit 0 when the loop stayed
// armed and tracking, 1 otherwise, 2 for bad arguments.
//
// --sleeping-harness instead times the hot benchmark's tick (bench_firmware's
// BM_LoopTickComputeNavFilter: LoopBench, lock-step, Sync and frames already waiting) but sleeps
// one period between ticks, as the real-time loop does: the same work, cold or warm, without the
// real-time driver, the ring link or the feeder thread (docs/firmware.md, "Real-time compute").
//
// Usage: bench_realtime [--seconds S] [--config FILE] [--period-ms P] [--log FILE]
//                       [--feed-phase-ms F] [--no-realtime-setup] [--sleeping-harness]
#include <sys/resource.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/firmware/drivers/realtime.hpp"
#include "auv/firmware/report/summary.hpp"
#include "auv/hal/candump_log.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/log_thread.hpp"
#include "loop_harness.hpp"
#include "realtime_feed.hpp"

namespace {

/// Page faults and context switches of the calling thread so far.
struct ThreadCounts {
  long minor_faults = 0;
  long major_faults = 0;
  long voluntary_switches = 0;
  long involuntary_switches = 0;
};
ThreadCounts thread_counts() {
  rusage ru{};
  ThreadCounts c;
  if (getrusage(RUSAGE_THREAD, &ru) == 0) {
    c.minor_faults = ru.ru_minflt;
    c.major_faults = ru.ru_majflt;
    c.voluntary_switches = ru.ru_nvcsw;
    c.involuntary_switches = ru.ru_nivcsw;
  }
  return c;
}
/// What happened on the loop thread between `a` and `b`, one summary line.
void print_thread_counts(const ThreadCounts& a, const ThreadCounts& b, std::uint64_t periods) {
  std::printf(
      "loop_thread: periods %llu minor_faults %ld major_faults %ld voluntary_switches %ld "
      "involuntary_switches %ld\n",
      static_cast<unsigned long long>(periods), b.minor_faults - a.minor_faults,
      b.major_faults - a.major_faults, b.voluntary_switches - a.voluntary_switches,
      b.involuntary_switches - a.involuntary_switches);
}

bool parse_positive(const char* text, double& out) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (errno != 0 || end == text || *end != '\0' || !(v > 0.0) || v > 1e6) {
    return false;
  }
  out = v;
  return true;
}

int usage(const char* why) {
  std::fprintf(stderr,
               "bench_realtime: %s\nusage: bench_realtime [--seconds S] [--config FILE] "
               "[--period-ms P] [--log FILE] [--feed-phase-ms F] [--no-realtime-setup] "
               "[--sleeping-harness]\n",
               why);
  return 2;
}

/// LoopBench's armed tick (lock-step), timed around step_firmware_only(), one period apart.
int run_sleeping_harness(const auv::firmware::FirmwareConfig& cfg, double seconds,
                         const auv::firmware::RealtimeSetup& rt) {
  namespace proto = auv::proto;
  auto b = std::make_unique<auv::firmware::test::LoopBench>(cfg);
  for (int i = 0; i < 10; ++i) {
    b->healthy_step();
  }
  b->arm();  // the handshake: request, challenge, confirm on the next step
  b->healthy_step();
  b->send_command(proto::CommandCode::kStartTrajectory);
  b->healthy_step();
  const auto period_ns = static_cast<auv::firmware::TimeNs>(cfg.loop.period_ms * 1e6);
  const auto ticks = static_cast<std::uint64_t>(seconds * 1e3 / cfg.loop.period_ms);
  std::printf(
      "bench_realtime: sleeping harness, %llu ticks %.1f ms apart (mlockall %s, "
      "SCHED_FIFO %s)\n",
      static_cast<unsigned long long>(ticks), cfg.loop.period_ms, rt.memory_locked ? "on" : "off",
      rt.sched_fifo ? "on" : "off");
  auto acc = std::make_unique<auv::firmware::TimingAccumulator>();
  const ThreadCounts before = thread_counts();
  auv::firmware::TimeNs deadline = auv::hal::monotonic_ns() + period_ns;
  for (std::uint64_t k = 0; k < ticks; ++k) {
    b->send_sensors();
    b->send_heartbeat();
    (void)auv::hal::sleep_until_ns(deadline);
    const auv::firmware::TimeNs t0 = auv::hal::monotonic_ns();
    (void)b->step_firmware_only();
    const auv::firmware::TimeNs t1 = auv::hal::monotonic_ns();
    b->drain_vehicle();
    acc->add_period(t0 - deadline, t1 - t0);
    deadline += period_ns;
  }
  print_thread_counts(before, thread_counts(), ticks);
  const auv::firmware::DurationHistogram& h = acc->compute_histogram();
  std::printf("compute_us: mean %.1f max %.1f\n", acc->stats().compute_mean_ns * 1e-3,
              static_cast<double>(acc->stats().compute_max_ns) * 1e-3);
  std::printf("compute_percentiles_us: p50 %.1f p99 %.1f max %.1f over_1ms %llu\n",
              static_cast<double>(h.quantile_ns(0.5)) * 1e-3,
              static_cast<double>(h.quantile_ns(0.99)) * 1e-3,
              static_cast<double>(h.max_ns()) * 1e-3,
              static_cast<unsigned long long>(h.overflow()));
  const bool tracking = b->loop().last().mode == auv::firmware::Mode::kArmed;
  std::printf("bench_realtime: %s\n", tracking ? "armed and tracking to the end"
                                               : "NOT armed at the end (see mode and failsafe)");
  return tracking ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 60.0;
  double period_ms = 0.0;
  std::string config_path = AUV_FW_DEFAULT_CONFIG;
  std::string log_path;
  bool realtime_setup = true;
  bool sleeping_harness = false;
  double phase_ms = -1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--seconds" && has_value) {
      if (!parse_positive(argv[++i], seconds))
        return usage("--seconds must be a positive number");
    } else if (a == "--period-ms" && has_value) {
      if (!parse_positive(argv[++i], period_ms))
        return usage("--period-ms must be a positive number");
    } else if (a == "--config" && has_value) {
      config_path = argv[++i];
    } else if (a == "--log" && has_value) {
      log_path = argv[++i];
    } else if (a == "--feed-phase-ms" && has_value) {
      if (!parse_positive(argv[++i], phase_ms))
        return usage("--feed-phase-ms must be a positive number");
    } else if (a == "--no-realtime-setup") {
      realtime_setup = false;
    } else if (a == "--sleeping-harness") {
      sleeping_harness = true;
    } else {
      return usage(("unknown or incomplete argument " + a).c_str());
    }
  }

  auv::firmware::FirmwareConfig cfg;
  std::string error;
  if (!auv::firmware::load_config(config_path, cfg, error)) {
    std::fprintf(stderr, "bench_realtime: %s\n", error.c_str());
    return 2;
  }
  if (period_ms > 0.0) {
    cfg.loop.period_ms = period_ms;
  }
  const auto period_ns = static_cast<auv::firmware::TimeNs>(cfg.loop.period_ms * 1e6);
  if (sleeping_harness) {
    auv::firmware::RealtimeSetup rt;
    if (realtime_setup) {
      rt = auv::firmware::setup_realtime(cfg.realtime, stderr);
    }
    return run_sleeping_harness(cfg, seconds, rt);
  }

  auto link = std::make_unique<auv::firmware::test::RingLink>();
  auv::hal::CandumpWriter writer;
  std::unique_ptr<auv::hal::FrameLog> frame_log;
  std::unique_ptr<auv::hal::LoggingCanBus> logging_bus;
  auv::hal::LogThread log_thread;
  if (!log_path.empty()) {
    if (!writer.open(log_path, error)) {
      std::fprintf(stderr, "bench_realtime: log %s\n", error.c_str());
      return 2;
    }
    frame_log = std::make_unique<auv::hal::FrameLog>(writer, "vcan0");
    logging_bus = std::make_unique<auv::hal::LoggingCanBus>(
        link->firmware, *frame_log, auv::hal::realtime_ns() - auv::hal::monotonic_ns(),
        auv::hal::TxStamp::kClock);
    log_thread.add_drain([&frame_log] { (void)frame_log->drain(); });
    if (!log_thread.start(error)) {
      std::fprintf(stderr, "bench_realtime: %s\n", error.c_str());
      return 1;
    }
  }
  auv::hal::CanBus& bus = logging_bus ? static_cast<auv::hal::CanBus&>(*logging_bus)
                                      : static_cast<auv::hal::CanBus&>(link->firmware);
  auto loop = std::make_unique<auv::firmware::CanAdapter>(cfg, bus);
  loop->announce();
  // The feeder and logger threads start before the real-time set-up: they stay SCHED_OTHER.
  // Started about now, as the loop's first deadline is one period from now: the feeder sends
  // phase_ms after each of the loop's deadlines (default half a period).
  auv::firmware::test::SensorFeeder feeder(
      link->vehicle, period_ns, 8,
      phase_ms > 0.0 ? static_cast<auv::firmware::TimeNs>(phase_ms * 1e6) : -1);
  feeder.start();

  auv::firmware::RealtimeSetup rt;
  if (realtime_setup) {
    rt = auv::firmware::setup_realtime(cfg.realtime, stderr);
  }
  std::printf(
      "bench_realtime: %.0f s, period %.1f ms, config %s, log %s (mlockall %s, SCHED_FIFO %s, "
      "affinity %s)\n",
      seconds, cfg.loop.period_ms, config_path.c_str(), log_path.empty() ? "off" : "on",
      rt.memory_locked ? "on" : "off", rt.sched_fifo ? "on" : "off", rt.affinity ? "on" : "off");
  std::fflush(stdout);
  const auto steps = static_cast<std::uint64_t>(seconds * 1e3 / cfg.loop.period_ms);
  std::atomic<bool> stop{false};
  auto acc = std::make_unique<auv::firmware::TimingAccumulator>();
  const ThreadCounts before = thread_counts();
  auv::firmware::run_realtime(*loop, period_ns, stop, steps, *acc);
  const ThreadCounts after = thread_counts();
  feeder.stop();
  log_thread.stop();

  auv::firmware::print_summary(stdout, *loop, acc->stats(), &acc->compute_histogram());
  print_thread_counts(before, after, acc->stats().periods);
  std::printf("feeder: periods %llu setpoint_frames %llu send_failures %llu\n",
              static_cast<unsigned long long>(feeder.periods()),
              static_cast<unsigned long long>(feeder.setpoint_frames()),
              static_cast<unsigned long long>(feeder.send_failures()));
  if (frame_log) {
    auv::firmware::print_log_summary(stdout, *frame_log, writer);
  }
  const bool tracking = loop->last().mode == auv::firmware::Mode::kArmed;
  std::printf("bench_realtime: %s\n", tracking ? "armed and tracking to the end"
                                               : "NOT armed at the end (see mode and failsafe)");
  return tracking ? 0 : 1;
}
