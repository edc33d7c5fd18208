#include "auv/firmware/drivers/realtime.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "auv/hal/clock.hpp"
#include "auv/hal/realtime.hpp"

namespace auv::firmware {

RealtimeSetup setup_realtime(const RealtimeConfig& cfg, std::FILE* warn) {
  hal::RealtimeConfig request;
  request.lock_memory = cfg.lock_memory;
  request.fifo_priority = cfg.sched_fifo_priority;
  request.cpu = cfg.cpu;
  request.prefault_stack_bytes = kPrefaultStackBytes;
  const hal::RealtimeReport report = hal::apply_realtime(request);
  const hal::RealtimeStep& lock = report.steps[hal::kStepMemoryLock];
  const hal::RealtimeStep& sched = report.steps[hal::kStepScheduler];
  const hal::RealtimeStep& affinity = report.steps[hal::kStepAffinity];

  RealtimeSetup out;
  out.memory_locked = lock.requested && lock.ok;
  out.sched_fifo = sched.requested && sched.ok;
  out.affinity = affinity.requested && affinity.ok;
  if (lock.requested && !lock.ok) {
    std::fprintf(warn, "auv-fw: warning: mlockall refused (%s); pages may be swapped out\n",
                 std::strerror(lock.error));
  }
  if (sched.requested && !sched.ok) {
    std::fprintf(warn,
                 "auv-fw: warning: SCHED_FIFO priority %d refused (%s); running SCHED_OTHER\n",
                 cfg.sched_fifo_priority, std::strerror(sched.error));
  }
  if (affinity.requested && !affinity.ok) {
    std::fprintf(warn, "auv-fw: warning: affinity to CPU %d refused (%s); not pinned\n", cfg.cpu,
                 std::strerror(affinity.error));
  }
  return out;
}

void DurationHistogram::add(std::int64_t ns) noexcept {
  const std::int64_t v = ns < 0 ? 0 : ns;
  const auto i = static_cast<std::size_t>(std::min<std::int64_t>(v / kBinNs, kBins));
  ++bins_[i];
  ++count_;
  max_ns_ = std::max(max_ns_, v);
}

std::int64_t DurationHistogram::quantile_ns(double q) const {
  if (count_ == 0) {
    return 0;
  }
  const double clamped = std::clamp(q, 0.0, 1.0);
  // The smallest rank r (1-based) with r >= q * count: the q-quantile's sample.
  auto rank = static_cast<std::uint64_t>(std::ceil(clamped * static_cast<double>(count_)));
  rank = std::clamp<std::uint64_t>(rank, 1U, count_);
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < kBins; ++i) {
    seen += bins_[i];
    if (seen >= rank) {
      return std::min(static_cast<std::int64_t>(i + 1) * kBinNs, max_ns_);
    }
  }
  return max_ns_;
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
  compute_hist_.add(compute_ns);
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

void run_realtime(CanAdapter& loop, TimeNs period_ns, const std::atomic<bool>& stop,
                  std::uint64_t max_steps, TimingAccumulator& acc) {
  TimeNs deadline = hal::monotonic_ns() + period_ns;
  std::uint32_t index = 0;
  std::uint64_t steps = 0;
  while (!stop.load(std::memory_order_relaxed) && (max_steps == 0 || steps < max_steps)) {
    (void)hal::sleep_until_ns(deadline);
    const TimeNs wake = hal::monotonic_ns();
    loop.poll(false);
    loop.step(wake, index++);
    const TimeNs done = hal::monotonic_ns();
    ++steps;
    acc.add_period(wake - deadline, done - wake);
    loop.set_timing(acc.stats());
    const NextDeadline next = next_deadline(deadline, done, period_ns);
    if (next.missed > 0) {
      acc.add_overrun(next.missed);
    }
    deadline = next.deadline_ns;
  }
}

TimingStats run_realtime(CanAdapter& loop, TimeNs period_ns, const std::atomic<bool>& stop,
                         std::uint64_t max_steps) {
  TimingAccumulator acc;
  run_realtime(loop, period_ns, stop, max_steps, acc);
  return acc.stats();
}

}  // namespace auv::firmware
