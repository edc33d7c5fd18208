// Monotonic time and absolute sleeps. The only clock the project reads (the firmware's loop, the
// tools, and the simulator's wall-time figures); everything else takes time as an argument.
#pragma once

#include <cstdint>

namespace auv::hal {

/// CLOCK_MONOTONIC in ns. Real-time safe (vDSO, no allocation).
std::int64_t monotonic_ns();
/// CLOCK_REALTIME in ns (wall time for logs; never for control).
std::int64_t realtime_ns();

enum class SleepResult : std::uint8_t {
  kOk = 0,          ///< woke at or after the deadline
  kDeadlinePassed,  ///< the deadline was already in the past; returned at once
  kError,           ///< clock_nanosleep failed with something other than EINTR
};

/// Sleep until CLOCK_MONOTONIC reaches deadline_ns (clock_nanosleep TIMER_ABSTIME), resuming
/// after signal interruptions (EINTR), so a periodic loop has no drift.
SleepResult sleep_until_ns(std::int64_t deadline_ns);

}  // namespace auv::hal
