// Monotonic clock and absolute sleep: post-conditions, not timing targets.
#include "auv/hal/clock.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/time.h>

namespace {
using namespace auv::hal;

TEST(Clock, MonotonicNeverGoesBackwards) {
  // Successive readings are non-decreasing.
  std::int64_t previous = monotonic_ns();
  for (int i = 0; i < 10000; ++i) {
    const std::int64_t now = monotonic_ns();
    ASSERT_GE(now, previous);
    previous = now;
  }
}

TEST(Clock, SleepUntilReturnsNoEarlierThanTheDeadline) {
  // After sleep_until_ns returns kOk the clock has reached the deadline.
  const std::int64_t deadline = monotonic_ns() + 2'000'000;
  EXPECT_EQ(sleep_until_ns(deadline), SleepResult::kOk);
  EXPECT_GE(monotonic_ns(), deadline);
}

TEST(Clock, PastDeadlineReturnsAtOnceAndSaysSo) {
  // A loop that overran learns it from the result instead of sleeping.
  EXPECT_EQ(sleep_until_ns(monotonic_ns() - 1'000'000), SleepResult::kDeadlinePassed);
}

volatile sig_atomic_t g_alarms = 0;
void on_alarm(int) {
  g_alarms = g_alarms + 1;
}

TEST(Clock, SleepSurvivesSignalInterruptions) {
  // SIGALRM every 1 ms during a 20 ms sleep (no SA_RESTART): EINTR is absorbed, deadline kept.
  struct sigaction sa {};
  sa.sa_handler = on_alarm;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  struct sigaction old {};
  ASSERT_EQ(sigaction(SIGALRM, &sa, &old), 0);
  itimerval timer{{0, 1000}, {0, 1000}};
  ASSERT_EQ(setitimer(ITIMER_REAL, &timer, nullptr), 0);
  g_alarms = 0;
  const std::int64_t deadline = monotonic_ns() + 20'000'000;
  const SleepResult r = sleep_until_ns(deadline);
  const std::int64_t woke = monotonic_ns();
  itimerval off{};
  setitimer(ITIMER_REAL, &off, nullptr);
  sigaction(SIGALRM, &old, nullptr);
  EXPECT_EQ(r, SleepResult::kOk);
  EXPECT_GE(woke, deadline);
  EXPECT_GT(g_alarms, 0);
}

}  // namespace
