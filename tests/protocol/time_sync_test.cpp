// TimeSync: the codec round trip of the 44-bit time, and the follower's offset estimation with
// jitter, an outlier, sequence gaps and a master restart.
#include "auv/protocol/time_sync.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>

#include "auv/protocol/codec.hpp"

namespace {

using auv::proto::TimeSync;
using auv::proto::TimeSyncFollower;
using auv::proto::TimeSyncFollowerConfig;
using auv::proto::TimeSyncVerdict;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kUs = 1'000;

TEST(TimeSyncCodec, RoundTripsTheFullTimeRange) {
  for (const std::uint64_t t_us : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{0xFFFFFFFFULL},
                                   std::uint64_t{0x100000000ULL}, std::uint64_t{123'456'789'012ULL},
                                   auv::proto::kTimeSyncTimeModulo_us - 1U}) {
    const TimeSync m{true, 77, t_us};
    const auto e = auv::proto::encode(m, 3);
    ASSERT_EQ(e.status, auv::proto::EncodeStatus::kOk) << t_us;
    EXPECT_EQ(e.frame.id, 0x011U);
    const auto d = auv::proto::decode<TimeSync>(e.frame);
    ASSERT_TRUE(d.ok()) << t_us;
    EXPECT_EQ(d.msg, m) << t_us;
  }
  // Times wrap modulo 2^44 us; sequences modulo 2^7.
  const auto e =
      auv::proto::encode(TimeSync{false, 130, auv::proto::kTimeSyncTimeModulo_us + 5U}, 0);
  const auto d = auv::proto::decode<TimeSync>(e.frame);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.msg.previous_time_us, 5U);
  EXPECT_EQ(d.msg.sequence, 2U);
  EXPECT_FALSE(d.msg.previous_valid);
}

/// A master whose clock is the follower's plus `offset_ns`, sending every `period_ns`.
struct Master {
  std::int64_t offset_ns = 0;
  std::int64_t period_ns = 500 * kMs;
  std::uint8_t sequence = 0;
  bool have_previous = false;
  std::int64_t previous_master_ns = 0;
  std::int64_t local_ns = 1'000 * kMs;  ///< follower time of the next transmission

  /// The next TimeSync; `rx_delay_ns` is added to its local reception time (latency, jitter).
  TimeSyncVerdict send(TimeSyncFollower& f, std::int64_t rx_delay_ns) {
    const TimeSync m{have_previous, sequence, static_cast<std::uint64_t>(previous_master_ns / kUs)};
    const TimeSyncVerdict v = f.on_time_sync(m, local_ns + rx_delay_ns);
    previous_master_ns = local_ns + offset_ns;
    have_previous = true;
    sequence = static_cast<std::uint8_t>((sequence + 1U) % 128U);
    local_ns += period_ns;
    return v;
  }
};

// Two agreeing measurements lock; with 50 us of uniform reception jitter on top of a 30 us
// latency the estimate stays within 80 us of the true offset (it is short by the latency).
TEST(TimeSyncFollower, LocksOnTwoAgreeingMeasurementsAndFiltersJitter) {
  TimeSyncFollower f;
  Master m;
  m.offset_ns = -7'300 * kMs - 123'456;
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::int64_t> jitter(0, 50 * kUs);
  EXPECT_EQ(m.send(f, 30 * kUs), TimeSyncVerdict::kNoPair);
  EXPECT_FALSE(f.synchronized(m.local_ns));
  EXPECT_EQ(m.send(f, 30 * kUs), TimeSyncVerdict::kCandidate);
  EXPECT_FALSE(f.locked());
  EXPECT_EQ(m.send(f, 30 * kUs), TimeSyncVerdict::kLocked);
  EXPECT_TRUE(f.synchronized(m.local_ns));
  EXPECT_NEAR(static_cast<double>(f.offset_ns()), static_cast<double>(m.offset_ns - 30 * kUs),
              1.0 * kUs);
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(m.send(f, 30 * kUs + jitter(rng)), TimeSyncVerdict::kAccepted);
    EXPECT_LE(std::abs(f.offset_ns() - m.offset_ns), 80 * kUs) << i;
  }
  EXPECT_EQ(f.counters().received, 103U);
  EXPECT_EQ(f.counters().measurements, 102U);
  EXPECT_EQ(f.counters().outliers, 0U);
  // to_master_ns maps the follower's clock onto the master's.
  EXPECT_EQ(f.to_master_ns(5 * kMs), 5 * kMs + f.offset_ns());
}

// A frame delayed by 40 ms (a stalled transmission) is rejected and does not move the estimate;
// the next measurement is accepted again.
TEST(TimeSyncFollower, RejectsAnOutlier) {
  TimeSyncFollower f;
  Master m;
  m.offset_ns = 2'500 * kMs;
  for (int i = 0; i < 5; ++i)
    m.send(f, 20 * kUs);
  ASSERT_TRUE(f.locked());
  const std::int64_t before = f.offset_ns();
  // The stalled frame itself is stamped late; its measurement is formed when the next arrives.
  EXPECT_EQ(m.send(f, 40 * kMs), TimeSyncVerdict::kAccepted);
  EXPECT_EQ(m.send(f, 20 * kUs), TimeSyncVerdict::kOutlier);
  EXPECT_EQ(f.offset_ns(), before);
  EXPECT_EQ(f.counters().outliers, 1U);
  EXPECT_EQ(m.send(f, 20 * kUs), TimeSyncVerdict::kAccepted);
  EXPECT_NEAR(static_cast<double>(f.offset_ns()), static_cast<double>(before), 1.0 * kUs);
  EXPECT_TRUE(f.synchronized(m.local_ns));
}

// A jitter spike during the lock is not trusted: a single measurement never locks.
TEST(TimeSyncFollower, DisagreeingFirstMeasurementsDoNotLock) {
  TimeSyncFollower f;
  Master m;
  m.send(f, 0);
  m.send(f, 50 * kMs);  // its measurement (formed by the next frame) is 50 ms short
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kCandidate);
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kCandidate);  // disagrees with the spiked candidate
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kLocked);
  EXPECT_EQ(f.offset_ns(), m.offset_ns);
}

// No pair across a lost TimeSync (sequence gap), across a gap longer than max_pair_gap_ns, or
// with previous_valid cleared.
TEST(TimeSyncFollower, PairsOnlyConsecutiveFramesOfOneMaster) {
  TimeSyncFollower f;
  Master m;
  m.send(f, 0);
  m.sequence = static_cast<std::uint8_t>(m.sequence + 1U);  // one TimeSync lost
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kNoPair);
  m.local_ns += 2'000 * kMs;  // silence longer than 1.5 s
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kNoPair);
  m.have_previous = false;
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kNoPair);
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kCandidate);
  EXPECT_EQ(f.counters().measurements, 1U);
  // The sequence wraps modulo 2^7 without breaking the pairing.
  m.sequence = 127;
  m.send(f, 0);
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kLocked);
}

// The master restarts with another clock: three outliers in a row unlock, the next agreeing
// measurement locks the new offset. Without TimeSync for holdover_ns, no longer synchronized.
TEST(TimeSyncFollower, RelocksAfterTheMasterClockStepsAndTimesOut) {
  TimeSyncFollowerConfig cfg;
  TimeSyncFollower f(cfg);
  Master m;
  m.offset_ns = 1'000 * kMs;
  for (int i = 0; i < 4; ++i)
    m.send(f, 0);
  ASSERT_TRUE(f.locked());
  m.offset_ns = -3'000 * kMs;
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kAccepted);  // still pairs with the old clock
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kOutlier);
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kOutlier);
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kUnlocked);
  EXPECT_FALSE(f.locked());
  EXPECT_EQ(m.send(f, 0), TimeSyncVerdict::kLocked);
  EXPECT_EQ(f.offset_ns(), -3'000 * kMs);
  EXPECT_EQ(f.counters().relocks, 1U);
  EXPECT_TRUE(f.synchronized(m.local_ns));
  EXPECT_FALSE(f.synchronized(m.local_ns + cfg.holdover_ns));
}

}  // namespace
