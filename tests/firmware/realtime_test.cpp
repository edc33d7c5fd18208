#include "auv/firmware/drivers/realtime.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { (void)std::fclose(f); }
};
/// A temporary file, closed however the test ends (a failing ASSERT returns early).
using TempFile = std::unique_ptr<std::FILE, FileCloser>;

using auv::firmware::next_deadline;
using auv::firmware::TimeNs;
using auv::firmware::TimingAccumulator;

constexpr TimeNs kP = 50'000'000;  // 50 ms
constexpr TimeNs kD = 1'000'000'000;

// A step that ends before the next grid point: next deadline is one period later, no overrun.
TEST(RealtimeSchedule, OnTimeStepAdvancesOnePeriod) {
  const auto n = next_deadline(kD, kD + kP / 10, kP);
  EXPECT_EQ(n.deadline_ns, kD + kP);
  EXPECT_EQ(n.missed, 0U);
}

// An overrun skips every passed grid point and lands on the first future one: no catch-up burst.
TEST(RealtimeSchedule, OverrunSkipsPassedPeriods) {
  const auto n = next_deadline(kD, kD + 3 * kP + kP / 5, kP);  // ended 3.2 periods later
  EXPECT_EQ(n.missed, 3U);
  EXPECT_EQ(n.deadline_ns, kD + 4 * kP);
  EXPECT_GT(n.deadline_ns, kD + 3 * kP + kP / 5);
}

// Ending exactly on the next grid point counts as missing it (it cannot be honoured any more).
TEST(RealtimeSchedule, EndingOnTheDeadlineIsAnOverrun) {
  const auto n = next_deadline(kD, kD + kP, kP);
  EXPECT_EQ(n.missed, 1U);
  EXPECT_EQ(n.deadline_ns, kD + 2 * kP);
}

// Jitter statistics use |wake - deadline|; compute time keeps mean and max; overruns add up.
TEST(RealtimeSchedule, TimingAccumulatorKeepsMeanMaxAndOverruns) {
  TimingAccumulator acc;
  acc.add_period(100, 1'000);
  acc.add_period(-300, 3'000);
  acc.add_overrun(2);
  const auto& s = acc.stats();
  EXPECT_EQ(s.periods, 2U);
  EXPECT_EQ(s.jitter_max_ns, 300);
  EXPECT_DOUBLE_EQ(s.jitter_mean_ns, 200.0);
  EXPECT_EQ(s.compute_max_ns, 3'000);
  EXPECT_DOUBLE_EQ(s.compute_mean_ns, 2'000.0);
  EXPECT_EQ(s.last_compute_ns, 3'000);
  EXPECT_EQ(s.overruns, 1U);
  EXPECT_EQ(s.skipped_periods, 2U);
}

// The compute histogram: 0.5 us bins to 1 ms, quantiles at their bin's upper edge (capped by the
// largest value), everything from 1 ms on in the overflow bin, which reports the maximum.
TEST(RealtimeSchedule, DurationHistogramQuantiles) {
  auv::firmware::DurationHistogram h;
  EXPECT_EQ(h.quantile_ns(0.99), 0);
  for (int i = 0; i < 97; ++i) {
    h.add(1'200);  // bin [1.0, 1.5) us
  }
  h.add(7'700);      // bin [7.5, 8.0) us
  h.add(7'900);      // same bin
  h.add(2'000'000);  // overflow
  EXPECT_EQ(h.count(), 100U);
  EXPECT_EQ(h.bin(2), 97U);
  EXPECT_EQ(h.bin(15), 2U);
  EXPECT_EQ(h.overflow(), 1U);
  EXPECT_EQ(h.quantile_ns(0.50), 1'500);
  EXPECT_EQ(h.quantile_ns(0.97), 1'500);
  EXPECT_EQ(h.quantile_ns(0.98), 8'000);
  EXPECT_EQ(h.quantile_ns(0.99), 8'000);
  EXPECT_EQ(h.quantile_ns(1.0), 2'000'000);
  EXPECT_EQ(h.max_ns(), 2'000'000);
  h.add(-5);  // a clock step backwards counts as 0, never out of range
  EXPECT_EQ(h.bin(0), 1U);
  // A single value: every quantile is that value (capped at the maximum, not the bin edge).
  auv::firmware::DurationHistogram one;
  one.add(1'234);
  EXPECT_EQ(one.quantile_ns(0.5), 1'234);
  EXPECT_EQ(one.quantile_ns(0.99), 1'234);
}

// The accumulator puts every period's compute time into its histogram.
TEST(RealtimeSchedule, TimingAccumulatorFillsTheComputeHistogram) {
  TimingAccumulator acc;
  for (int i = 0; i < 10; ++i) {
    acc.add_period(0, 2'100 + i);
  }
  EXPECT_EQ(acc.compute_histogram().count(), 10U);
  EXPECT_EQ(acc.compute_histogram().bin(4), 10U);
  EXPECT_EQ(acc.compute_histogram().quantile_ns(0.99), 2'109);
}

// Nothing requested, nothing done and nothing printed.
TEST(RealtimeSchedule, SetupWithNothingRequestedIsSilent) {
  auv::firmware::RealtimeConfig cfg;
  cfg.lock_memory = false;
  cfg.sched_fifo_priority = 0;
  cfg.cpu = -1;
  const TempFile warn(std::tmpfile());
  ASSERT_NE(warn, nullptr);
  const auto r = auv::firmware::setup_realtime(cfg, warn.get());
  EXPECT_FALSE(r.memory_locked || r.sched_fifo || r.affinity);
  EXPECT_EQ(std::ftell(warn.get()), 0L);
}

// A refused request (a CPU beyond any cpu set) prints exactly its one documented warning line and
// the set-up reports it off.
TEST(RealtimeSchedule, RefusedAffinityPrintsOneWarningLine) {
  auv::firmware::RealtimeConfig cfg;
  cfg.lock_memory = false;
  cfg.sched_fifo_priority = 0;
  cfg.cpu = 100000;
  const TempFile warn(std::tmpfile());
  ASSERT_NE(warn, nullptr);
  const auto r = auv::firmware::setup_realtime(cfg, warn.get());
  EXPECT_FALSE(r.affinity);
  ASSERT_EQ(std::fseek(warn.get(), 0, SEEK_SET), 0);
  char line[256] = {};
  ASSERT_NE(std::fgets(line, sizeof(line), warn.get()), nullptr);
  EXPECT_STREQ(line,
               "auv-fw: warning: affinity to CPU 100000 refused (Invalid argument); not pinned\n");
  EXPECT_EQ(std::fgets(line, sizeof(line), warn.get()), nullptr);
}

}  // namespace
