// The firmware's time base with plain values: per-sensor sample-time resolution (sensor stamp,
// receive stamp minus latency), sample-age statistics, and the TimeSync master's schedule.
#include "auv/firmware/can/time_base.hpp"

#include <gtest/gtest.h>

#include <array>

#include "auv/firmware/can/can_adapter.hpp"

namespace {

using auv::firmware::resolve_sample_time;
using auv::firmware::SensorId;
using auv::firmware::SensorStampConfig;
using auv::firmware::StampSource;
using auv::firmware::TimeBase;
using auv::firmware::TimeConfig;
using auv::firmware::TimeNs;
using auv::proto::TimeSync;

constexpr TimeNs kMs = 1'000'000;
constexpr std::array<double, 4> kTimeouts{1000.0, 5000.0, 250.0, 100.0};

// "sensor": the frame's 14-bit sample_time unwrapped against now; the reception time is unused.
TEST(TimeBase, SensorStampUnwrapsTheFramesSampleTime) {
  const SensorStampConfig cfg{StampSource::kSensor, 60.0};
  const TimeNs now = 20'000 * kMs;  // low 14 bits of 20000 ms: 3616
  EXPECT_EQ(resolve_sample_time(cfg, 3600, 12'345 * kMs, now), 19'984 * kMs);
  EXPECT_EQ(resolve_sample_time(cfg, 3616, 0, now), now);
  EXPECT_EQ(resolve_sample_time(cfg, 3600, 0, now), auv::firmware::unwrap_sample_time(3600, now));
}

// "receive": reception time minus the configured latency, to the ns; sample_time is ignored.
TEST(TimeBase, ReceiveStampSubtractsTheLatencyFromTheReceptionTime) {
  const SensorStampConfig cfg{StampSource::kReceive, 62.5};
  const TimeNs rx = 1'000'000 * kMs + 123;
  const TimeNs now = rx + 7 * kMs;
  EXPECT_EQ(resolve_sample_time(cfg, 0, rx, now), rx - 62'500'000);
  EXPECT_EQ(resolve_sample_time(cfg, 9999, rx, now), rx - 62'500'000);
  const SensorStampConfig zero{StampSource::kReceive, 0.0};
  EXPECT_EQ(resolve_sample_time(zero, 0, rx, now), rx);
  const SensorStampConfig sub_ms{StampSource::kReceive, 0.0004};  // rounds to 400 ns
  EXPECT_EQ(resolve_sample_time(sub_ms, 0, rx, now), rx - 400);
}

// Each sensor resolves with its own configuration, and its ages are kept: count, last, mean,
// max, and samples already older than the sensor's timeout when they arrived.
TEST(TimeBase, ResolvesPerSensorAndKeepsAgeStatistics) {
  TimeConfig cfg;
  cfg.stamp[static_cast<std::size_t>(SensorId::kDvl)] = {StampSource::kReceive, 60.0};
  TimeBase tb(cfg, kTimeouts);
  const TimeNs now = 100'000 * kMs;  // low bits of 100000 ms: 1696
  // The DVL's sample_time is garbage (a free-running clock): ignored.
  EXPECT_EQ(tb.sample_time(SensorId::kDvl, 12'000, now - 10 * kMs, now), now - 70 * kMs);
  EXPECT_EQ(tb.sample_time(SensorId::kDvl, 77, now - 30 * kMs, now), now - 90 * kMs);
  // The AHRS follows: its sample_time is used. 1696 - 5 ms, then one 200 ms old (stale: 100 ms).
  EXPECT_EQ(tb.sample_time(SensorId::kAhrs, 1691, now, now), now - 5 * kMs);
  EXPECT_EQ(tb.sample_time(SensorId::kAhrs, 1496, now, now), now - 200 * kMs);
  const auto& dvl = tb.ages(SensorId::kDvl);
  EXPECT_EQ(dvl.samples, 2U);
  EXPECT_EQ(dvl.last_age_ns, 90 * kMs);
  EXPECT_EQ(dvl.max_age_ns, 90 * kMs);
  EXPECT_DOUBLE_EQ(dvl.mean_age_ns, 80.0 * kMs);
  EXPECT_EQ(dvl.stale_on_arrival, 0U);
  const auto& ahrs = tb.ages(SensorId::kAhrs);
  EXPECT_EQ(ahrs.samples, 2U);
  EXPECT_EQ(ahrs.stale_on_arrival, 1U);
  EXPECT_EQ(ahrs.max_age_ns, 200 * kMs);
  EXPECT_EQ(tb.ages(SensorId::kDepth).samples, 0U);
  EXPECT_EQ(tb.stamp(SensorId::kDvl).source, StampSource::kReceive);
  EXPECT_EQ(tb.stamp(SensorId::kAhrs).source, StampSource::kSensor);
}

// The schedule: the first step sends (no previous time), then every period on the first one's
// grid; each TimeSync carries the previous one's time in us and the next sequence number.
TEST(TimeBase, TimeSyncScheduleCarriesThePreviousTransmissionTime) {
  TimeConfig cfg;
  cfg.sync_period_ms = 500.0;
  TimeBase tb(cfg, kTimeouts);
  TimeSync m;
  const TimeNs t0 = 3'000 * kMs + 1'234;  // real time: an arbitrary CLOCK_MONOTONIC instant
  ASSERT_TRUE(tb.time_sync_due(t0, m));
  EXPECT_FALSE(m.previous_valid);
  EXPECT_EQ(m.sequence, 0U);
  tb.time_sync_sent(true);
  int sent = 1;
  TimeNs previous = t0;
  // 50 ms steps with up to 0.3 ms of late wake-up: one TimeSync every 10 steps.
  for (int k = 1; k <= 40; ++k) {
    const TimeNs now = t0 + TimeNs{k} * 50 * kMs + TimeNs{k % 3} * 100'000;
    if (tb.time_sync_due(now, m)) {
      EXPECT_EQ(k % 10, 0) << k;
      EXPECT_TRUE(m.previous_valid);
      EXPECT_EQ(m.sequence, sent);
      EXPECT_EQ(m.previous_time_us, static_cast<std::uint64_t>(previous / 1000));
      tb.time_sync_sent(true);
      previous = now;
      ++sent;
    }
  }
  EXPECT_EQ(sent, 5);
  EXPECT_EQ(tb.time_syncs_sent(), 5U);
}

// A TimeSync that did not go out is not referred to: the next one says previous_valid = false
// (its sequence still advances, so a follower cannot pair across it). A step late by more than a
// period re-aligns the grid instead of sending a burst.
TEST(TimeBase, FailedTransmissionAndLateStepsAreHandled) {
  TimeConfig cfg;
  cfg.sync_period_ms = 100.0;
  TimeBase tb(cfg, kTimeouts);
  TimeSync m;
  ASSERT_TRUE(tb.time_sync_due(0, m));
  tb.time_sync_sent(false);
  ASSERT_TRUE(tb.time_sync_due(100 * kMs, m));
  EXPECT_FALSE(m.previous_valid);
  EXPECT_EQ(m.sequence, 1U);
  tb.time_sync_sent(true);
  ASSERT_TRUE(tb.time_sync_due(450 * kMs, m));  // 2.5 periods late
  EXPECT_TRUE(m.previous_valid);
  EXPECT_EQ(m.previous_time_us, 100'000U);
  tb.time_sync_sent(true);
  EXPECT_FALSE(tb.time_sync_due(500 * kMs, m));  // next due at 550 ms, not at 500
  EXPECT_TRUE(tb.time_sync_due(550 * kMs, m));
  EXPECT_EQ(tb.time_syncs_sent(), 2U);
}

// Lock-step: step times are exact multiples of the period; the schedule is exact too, so two
// runs give the same TimeSync frames (the loop test checks them on the wire).
TEST(TimeBase, LockStepScheduleIsExact) {
  TimeConfig cfg;
  cfg.sync_period_ms = 500.0;
  TimeBase tb(cfg, kTimeouts);
  TimeSync m;
  int sent = 0;
  for (TimeNs t = 0; t <= 2'000 * kMs; t += 50 * kMs) {
    if (tb.time_sync_due(t, m)) {
      EXPECT_EQ(t % (500 * kMs), 0) << t;
      if (sent > 0) {
        EXPECT_EQ(m.previous_time_us, static_cast<std::uint64_t>((t - 500 * kMs) / 1000));
      }
      tb.time_sync_sent(true);
      ++sent;
    }
  }
  EXPECT_EQ(sent, 5);
}

TEST(TimeBase, StampSourceNames) {
  StampSource s = StampSource::kSensor;
  EXPECT_TRUE(auv::firmware::parse_stamp_source("receive", s));
  EXPECT_EQ(s, StampSource::kReceive);
  EXPECT_EQ(auv::firmware::to_string(s), "receive");
  EXPECT_TRUE(auv::firmware::parse_stamp_source("sensor", s));
  EXPECT_EQ(s, StampSource::kSensor);
  EXPECT_FALSE(auv::firmware::parse_stamp_source("kernel", s));
}

}  // namespace
