#include "auv/firmware/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "auv/hal/clock.hpp"

namespace auv::firmware {

RealtimeSetup setup_realtime(const RealtimeConfig& cfg, std::FILE* warn) {
  RealtimeSetup out;
  if (cfg.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      out.memory_locked = true;
    } else {
      std::fprintf(warn, "auv-fw: warning: mlockall refused (%s); pages may be swapped out\n",
                   std::strerror(errno));
    }
  }
  if (cfg.sched_fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = cfg.sched_fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      out.sched_fifo = true;
    } else {
      std::fprintf(warn,
                   "auv-fw: warning: SCHED_FIFO priority %d refused (%s); running SCHED_OTHER\n",
                   cfg.sched_fifo_priority, std::strerror(rc));
    }
  }
  if (cfg.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<std::size_t>(cfg.cpu), &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (rc == 0) {
      out.affinity = true;
    } else {
      std::fprintf(warn, "auv-fw: warning: affinity to CPU %d refused (%s); not pinned\n", cfg.cpu,
                   std::strerror(rc));
    }
  }
  return out;
}

void TimingAccumulator::add_period(std::int64_t jitter_ns, std::int64_t compute_ns) {
  const std::int64_t j = jitter_ns < 0 ? -jitter_ns : jitter_ns;
  ++stats_.periods;
  jitter_sum_ns_ += static_cast<double>(j);
  compute_sum_ns_ += static_cast<double>(compute_ns);
  stats_.jitter_max_ns = std::max(stats_.jitter_max_ns, j);
  stats_.compute_max_ns = std::max(stats_.compute_max_ns, compute_ns);
  stats_.jitter_mean_ns = jitter_sum_ns_ / static_cast<double>(stats_.periods);
  stats_.compute_mean_ns = compute_sum_ns_ / static_cast<double>(stats_.periods);
  stats_.last_compute_ns = compute_ns;
}

void TimingAccumulator::add_overrun(std::uint64_t skipped_periods) {
  ++stats_.overruns;
  stats_.skipped_periods += skipped_periods;
}

NextDeadline next_deadline(TimeNs deadline_ns, TimeNs done_ns, TimeNs period_ns) {
  NextDeadline out;
  out.deadline_ns = deadline_ns + period_ns;
  if (done_ns >= out.deadline_ns) {
    // Every grid point that passed during the step is skipped: the loop re-aligns to the first
    // future point instead of bursting through the missed ones.
    out.missed = static_cast<std::uint64_t>((done_ns - out.deadline_ns) / period_ns) + 1U;
    out.deadline_ns += static_cast<TimeNs>(out.missed) * period_ns;
  }
  return out;
}

TimingStats run_realtime(FirmwareLoop& loop, TimeNs period_ns, const std::atomic<bool>& stop,
                         std::uint64_t max_steps) {
  TimingAccumulator acc;
  TimeNs deadline = hal::monotonic_ns() + period_ns;
  std::uint32_t index = 0;
  while (!stop.load(std::memory_order_relaxed) &&
         (max_steps == 0 || acc.stats().periods < max_steps)) {
    (void)hal::sleep_until_ns(deadline);
    const TimeNs wake = hal::monotonic_ns();
    loop.poll(false);
    loop.step(wake, index++);
    const TimeNs done = hal::monotonic_ns();
    acc.add_period(wake - deadline, done - wake);
    loop.set_timing(acc.stats());
    const NextDeadline next = next_deadline(deadline, done, period_ns);
    if (next.missed > 0) {
      acc.add_overrun(next.missed);
    }
    deadline = next.deadline_ns;
  }
  return acc.stats();
}

}  // namespace auv::firmware
