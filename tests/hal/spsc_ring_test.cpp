// SpscRing: order, full-ring refusal counted, wrap-around, and a two-thread hand-over that loses
// nothing and reorders nothing.
#include "auv/hal/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>

namespace {

using auv::hal::SpscRing;

TEST(SpscRing, FifoOrderAndFullRefusalCounted) {
  SpscRing<int, 4> ring;
  for (int i = 0; i < 4; ++i)
    EXPECT_TRUE(ring.try_push(i));
  EXPECT_FALSE(ring.try_push(99));
  EXPECT_EQ(ring.dropped(), 1U);
  EXPECT_EQ(ring.size(), 4U);
  int v = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.try_pop(v));
  EXPECT_EQ(ring.size(), 0U);
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<std::uint32_t, 8> ring;
  std::uint32_t next_in = 0;
  std::uint32_t next_out = 0;
  for (int round = 0; round < 1000; ++round) {
    for (int k = 0; k < 5; ++k)
      ASSERT_TRUE(ring.try_push(next_in++));
    std::uint32_t v = 0;
    for (int k = 0; k < 5; ++k) {
      ASSERT_TRUE(ring.try_pop(v));
      ASSERT_EQ(v, next_out++);
    }
  }
  EXPECT_EQ(ring.dropped(), 0U);
}

TEST(SpscRing, TwoThreadsLoseNothingThatWasAccepted) {
  static SpscRing<std::uint64_t, 64> ring;
  constexpr std::uint64_t kItems = 200000;
  std::uint64_t accepted = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kItems; ++i) {
      while (!ring.try_push(i)) {
      }
      ++accepted;
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t v = 0;
  while (expected < kItems) {
    if (ring.try_pop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    }
  }
  producer.join();
  EXPECT_EQ(accepted, kItems);
}

}  // namespace
