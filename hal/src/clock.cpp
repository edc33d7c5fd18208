#include "auv/hal/clock.hpp"

#include <cerrno>
#include <ctime>

#include "auv/hal/time.hpp"

namespace auv::hal {

namespace {

std::int64_t read_clock(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + static_cast<std::int64_t>(ts.tv_nsec);
}
}  // namespace

std::int64_t monotonic_ns() {
  return read_clock(CLOCK_MONOTONIC);
}
std::int64_t realtime_ns() {
  return read_clock(CLOCK_REALTIME);
}

SleepResult sleep_until_ns(std::int64_t deadline_ns) {
  if (deadline_ns <= monotonic_ns()) {
    return SleepResult::kDeadlinePassed;
  }
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  for (;;) {
    // clock_nanosleep returns the error number instead of setting errno.
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (rc == 0) {
      return SleepResult::kOk;
    }
    if (rc != EINTR) {
      return SleepResult::kError;
    }
  }
}

}  // namespace auv::hal
