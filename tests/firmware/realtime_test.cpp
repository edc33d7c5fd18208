#include "auv/firmware/realtime.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace {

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

// Nothing requested, nothing done and nothing printed.
TEST(RealtimeSchedule, SetupWithNothingRequestedIsSilent) {
  auv::firmware::RealtimeConfig cfg;
  cfg.lock_memory = false;
  cfg.sched_fifo_priority = 0;
  cfg.cpu = -1;
  std::FILE* warn = std::tmpfile();
  ASSERT_NE(warn, nullptr);
  const auto r = auv::firmware::setup_realtime(cfg, warn);
  EXPECT_FALSE(r.memory_locked || r.sched_fifo || r.affinity);
  EXPECT_EQ(std::ftell(warn), 0L);
  std::fclose(warn);
}

// A refused request (a CPU beyond any cpu set) prints exactly its one documented warning line and
// the set-up reports it off.
TEST(RealtimeSchedule, RefusedAffinityPrintsOneWarningLine) {
  auv::firmware::RealtimeConfig cfg;
  cfg.lock_memory = false;
  cfg.sched_fifo_priority = 0;
  cfg.cpu = 100000;
  std::FILE* warn = std::tmpfile();
  ASSERT_NE(warn, nullptr);
  const auto r = auv::firmware::setup_realtime(cfg, warn);
  EXPECT_FALSE(r.affinity);
  std::rewind(warn);
  char line[256] = {};
  ASSERT_NE(std::fgets(line, sizeof(line), warn), nullptr);
  EXPECT_STREQ(line,
               "auv-fw: warning: affinity to CPU 100000 refused (Invalid argument); not pinned\n");
  EXPECT_EQ(std::fgets(line, sizeof(line), warn), nullptr);
  std::fclose(warn);
}

}  // namespace
