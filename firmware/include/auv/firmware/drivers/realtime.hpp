// Scheduling of CanAdapter: real-time set-up and the real-time driver (the lock-step one is
// lockstep.hpp).
//
// Real time: absolute deadlines t0 + k * period on CLOCK_MONOTONIC (hal::sleep_until_ns, which is
// clock_nanosleep TIMER_ABSTIME with EINTR resumed). Each period: wake, poll(), step(now). A step
// that ends after the next deadline is an overrun; every deadline already passed is then skipped
// (counted) and the loop waits for the first future one: never a burst of catch-up steps.
// Wake-up jitter (|wake - deadline|) and compute time (poll + step) are kept as statistics and
// handed to the loop, which sends them in telemetry; compute time also goes into a fixed-bin
// histogram (ComputeHistogram) for its p50/p99 in auv-fw's summary.
//
// Lock-step: one step per Sync frame at the Sync's bus time; same poll()/step() otherwise
// (LockstepDriver, lockstep.hpp).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"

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

/// Stack auv-fw's real-time set-up writes once (hal::RealtimeConfig::prefault_stack_bytes) so
/// that the loop's deepest call never faults a stack page in: 512 KiB, far above the loop's use.
inline constexpr std::size_t kPrefaultStackBytes = std::size_t{512} * 1024U;

/// Fixed-bin histogram of durations: kBins bins of kBinNs (0.5 us) from 0 to 1 ms, and one
/// overflow bin for everything longer. add() is O(1) and allocation-free (16 KiB, inline).
/// Quantiles are the upper edge of the bin that holds them (so p99 <= quantile_ns(0.99) exactly,
/// within 0.5 us), capped by the largest value seen; in the overflow bin they are the largest
/// value.
class DurationHistogram {
 public:
  static constexpr std::int64_t kBinNs = 500;
  static constexpr std::size_t kBins = 2000;  ///< 2000 * 0.5 us = 1 ms

  void add(std::int64_t ns) noexcept;
  std::uint64_t count() const { return count_; }
  /// Values of 1 ms or more.
  std::uint64_t overflow() const { return bins_[kBins]; }
  std::int64_t max_ns() const { return max_ns_; }
  /// The q-quantile (0 < q <= 1) as above; 0 when empty.
  std::int64_t quantile_ns(double q) const;
  /// Count in bin i (0..kBins; kBins is the overflow bin).
  std::uint64_t bin(std::size_t i) const { return i <= kBins ? bins_[i] : 0U; }

 private:
  std::array<std::uint64_t, kBins + 1> bins_{};
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

/// Online statistics of the scheduler (allocation-free).
class TimingAccumulator {
 public:
  void add_period(std::int64_t jitter_ns, std::int64_t compute_ns);
  void add_overrun(std::uint64_t skipped_periods);
  const TimingStats& stats() const { return stats_; }
  /// Every period's compute time (poll + step).
  const DurationHistogram& compute_histogram() const { return compute_hist_; }

 private:
  TimingStats stats_{};
  DurationHistogram compute_hist_{};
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

/// Runs `loop` in real time until `stop` is set or `max_steps` steps ran (0 = unlimited),
/// accumulating into `acc` (which may hold earlier periods). Allocation-free: every period is
/// sleep, poll(), step(), statistics (tests/firmware/alloc_free_test.cpp counts it).
void run_realtime(CanAdapter& loop, TimeNs period_ns, const std::atomic<bool>& stop,
                  std::uint64_t max_steps, TimingAccumulator& acc);
/// The same with a fresh accumulator; returns the final statistics.
TimingStats run_realtime(CanAdapter& loop, TimeNs period_ns, const std::atomic<bool>& stop,
                         std::uint64_t max_steps);

}  // namespace auv::firmware
