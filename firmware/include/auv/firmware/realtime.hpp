// Scheduling of FirmwareLoop: real-time set-up and the two drivers (real time, lock-step).
//
// Real time: absolute deadlines t0 + k * period on CLOCK_MONOTONIC (hal::sleep_until_ns, which is
// clock_nanosleep TIMER_ABSTIME with EINTR resumed). Each period: wake, poll(), step(now). A step
// that ends after the next deadline is an overrun; every deadline already passed is then skipped
// (counted) and the loop waits for the first future one: never a burst of catch-up steps.
// Wake-up jitter (|wake - deadline|) and compute time (poll + step) are kept as statistics and
// handed to the loop, which sends them in telemetry.
//
// Lock-step: one step per Sync frame at the Sync's bus time; same poll()/step() otherwise.
#pragma once

#include <atomic>
#include <cstdio>

#include "auv/firmware/config.hpp"
#include "auv/firmware/firmware_loop.hpp"

namespace auv::firmware {

struct RealtimeSetup {
  bool memory_locked = false;
  bool sched_fifo = false;
  bool affinity = false;
};

/// Start-up only. Requests what `cfg` asks for (mlockall, SCHED_FIFO at the priority, CPU
/// affinity) for the calling thread; each refused request prints one line to `warn`, e.g.
///   auv-fw: warning: SCHED_FIFO priority 80 refused (Operation not permitted); running SCHED_OTHER
/// and the loop goes on without it.
RealtimeSetup setup_realtime(const RealtimeConfig& cfg, std::FILE* warn);

/// Online statistics of the scheduler (allocation-free).
class TimingAccumulator {
 public:
  void add_period(std::int64_t jitter_ns, std::int64_t compute_ns);
  void add_overrun(std::uint64_t skipped_periods);
  const TimingStats& stats() const { return stats_; }

 private:
  TimingStats stats_{};
  double jitter_sum_ns_ = 0.0;
  double compute_sum_ns_ = 0.0;
};

/// The deadline after a step that started at `deadline_ns` and ended at `done_ns`: the next point
/// of the grid after `done_ns`, never one already passed. `missed` counts the grid points that
/// passed during the step (0 = on time; > 0 = an overrun whose `missed` periods are skipped).
struct NextDeadline {
  TimeNs deadline_ns = 0;
  std::uint64_t missed = 0;
};
NextDeadline next_deadline(TimeNs deadline_ns, TimeNs done_ns, TimeNs period_ns);

/// Runs `loop` in real time until `stop` is set or `max_steps` steps ran (0 = unlimited).
/// Returns the final statistics.
TimingStats run_realtime(FirmwareLoop& loop, TimeNs period_ns, const std::atomic<bool>& stop,
                         std::uint64_t max_steps);

}  // namespace auv::firmware
