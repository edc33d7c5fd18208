// Real-time process set-up for the control loop: lock memory, SCHED_FIFO, CPU affinity, stack
// prefault; and the process's peak memory for reports. Start-up only (system calls, may fail for
// lack of privilege). Every requested step is attempted and reported with its errno; the caller
// decides whether a failure is fatal (on the vehicle it should be; on a developer machine a warning
// may do).
#pragma once

#include <array>
#include <cstddef>
#include <string>

namespace auv::hal {

struct RealtimeConfig {
  bool lock_memory = false;              ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  int fifo_priority = 0;                 ///< 0: leave the scheduler; 1..99: SCHED_FIFO priority
  int cpu = -1;                          ///< -1: no affinity; else pin the calling thread to it
  std::size_t prefault_stack_bytes = 0;  ///< touch this much stack now (after locking memory)
};

struct RealtimeStep {
  const char* what = "";  ///< "mlockall", "sched_setscheduler", "affinity", "prefault_stack"
  bool requested = false;
  bool ok = false;  ///< meaningful when requested
  int error = 0;    ///< errno when it failed
};

/// Index of each step in RealtimeReport::steps.
inline constexpr std::size_t kStepMemoryLock = 0;
inline constexpr std::size_t kStepPrefaultStack = 1;
inline constexpr std::size_t kStepScheduler = 2;
inline constexpr std::size_t kStepAffinity = 3;

struct RealtimeReport {
  std::array<RealtimeStep, 4> steps{};  ///< indexed by kStep*
  /// True when every requested step succeeded.
  bool all_ok() const;
  /// One line per requested step, e.g. "sched_setscheduler(SCHED_FIFO, 80): Operation not
  /// permitted".
  std::string describe() const;
};

/// Apply `config` to the calling thread / process, in the order memory lock, stack prefault,
/// scheduler, affinity.
RealtimeReport apply_realtime(const RealtimeConfig& config);

/// Peak resident set size of this process in KiB (getrusage ru_maxrss), or -1 if unavailable.
/// Not for the loop path (a system call); for end-of-run reports.
long peak_rss_kib();

}  // namespace auv::hal
