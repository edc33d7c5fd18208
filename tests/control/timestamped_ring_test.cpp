// TimestampedRing: the one fixed-capacity history (wrap-around, counted overwrites, lookup by
// time, iteration), checked by hand and against a std::deque reference.
#include "auv/control/timestamped_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <deque>
#include <limits>
#include <random>
#include <utility>
#include <vector>

namespace auv::control {
namespace {

template <typename Ring>
std::vector<std::int64_t> times_oldest_first(const Ring& ring) {
  std::vector<std::int64_t> out;
  for (const auto& e : ring) {
    out.push_back(e.t_ns);
  }
  return out;
}

TEST(TimestampedRing, StartsEmptyWithNoOverwrites) {
  const TimestampedRing<int, 4> ring;
  EXPECT_TRUE(ring.empty());
  EXPECT_FALSE(ring.full());
  EXPECT_EQ(ring.size(), 0U);
  EXPECT_EQ(ring.capacity(), 4U);
  EXPECT_EQ(ring.overwrites(), 0U);
  EXPECT_EQ(ring.begin(), ring.end());
  EXPECT_EQ(ring.newest_at_or_before(std::numeric_limits<std::int64_t>::max()), nullptr);
}

TEST(TimestampedRing, FillsInOrderWithoutOverwriting) {
  TimestampedRing<int, 3> ring;
  ring.push(10, 1);
  ring.push(20, 2);
  ring.push(30, 3);
  EXPECT_TRUE(ring.full());
  EXPECT_EQ(ring.overwrites(), 0U);
  EXPECT_EQ(ring.oldest().value, 1);
  EXPECT_EQ(ring.newest().value, 3);
  EXPECT_EQ(ring.from_newest(1).value, 2);
  EXPECT_EQ(ring.from_oldest(2).value, 3);
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{10, 20, 30}));
}

TEST(TimestampedRing, PushIntoFullRingOverwritesOldestAndCountsIt) {
  TimestampedRing<int, 3> ring;
  for (int i = 1; i <= 8; ++i) {
    ring.push(std::int64_t{10} * i, i);
  }
  // Wrapped twice: the latest three remain, five were overwritten.
  EXPECT_EQ(ring.size(), 3U);
  EXPECT_EQ(ring.overwrites(), 5U);
  EXPECT_EQ(ring.oldest().value, 6);
  EXPECT_EQ(ring.newest().value, 8);
  EXPECT_EQ(ring.from_newest(2).value, 6);
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{60, 70, 80}));
}

TEST(TimestampedRing, LookupFindsNewestAtOrBeforeTime) {
  TimestampedRing<int, 4> ring;
  for (int i = 1; i <= 6; ++i) {
    ring.push(std::int64_t{10} * i, i);  // holds 30, 40, 50, 60
  }
  // Before the oldest: nothing (older samples were overwritten).
  EXPECT_EQ(ring.newest_at_or_before(29), nullptr);
  // At the oldest, between two, at one, at and after the newest.
  ASSERT_NE(ring.newest_at_or_before(30), nullptr);
  EXPECT_EQ(ring.newest_at_or_before(30)->value, 3);
  EXPECT_EQ(ring.newest_at_or_before(45)->value, 4);
  EXPECT_EQ(ring.newest_at_or_before(50)->value, 5);
  EXPECT_EQ(ring.newest_at_or_before(60)->value, 6);
  EXPECT_EQ(ring.newest_at_or_before(1'000)->value, 6);
}

TEST(TimestampedRing, LookupOfEqualTimesReturnsTheLaterPush) {
  TimestampedRing<int, 4> ring;
  ring.push(10, 1);
  ring.push(20, 2);
  ring.push(20, 3);
  EXPECT_EQ(ring.newest_at_or_before(20)->value, 3);
  EXPECT_EQ(ring.newest_at_or_before(19)->value, 1);
}

TEST(TimestampedRing, CapacityOneKeepsOnlyTheNewest) {
  TimestampedRing<int, 1> ring;
  ring.push(5, 1);
  EXPECT_TRUE(ring.full());
  ring.push(7, 2);
  ring.push(9, 3);
  EXPECT_EQ(ring.size(), 1U);
  EXPECT_EQ(ring.overwrites(), 2U);
  EXPECT_EQ(ring.newest().value, 3);
  EXPECT_EQ(ring.oldest().value, 3);
  EXPECT_EQ(ring.newest_at_or_before(8), nullptr);
  EXPECT_EQ(ring.newest_at_or_before(9)->value, 3);
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{9}));
}

TEST(TimestampedRing, ClearEmptiesButKeepsTheOverwriteCount) {
  TimestampedRing<int, 2> ring;
  ring.push(1, 1);
  ring.push(2, 2);
  ring.push(3, 3);
  ring.clear();
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.begin(), ring.end());
  EXPECT_EQ(ring.overwrites(), 1U);
  ring.push(4, 4);
  EXPECT_EQ(ring.size(), 1U);
  EXPECT_EQ(ring.newest().value, 4);
  EXPECT_EQ(ring.oldest().t_ns, 4);
}

TEST(TimestampedRing, NewestIsWritableInPlace) {
  TimestampedRing<int, 2> ring;
  ring.push(1, 1);
  ring.push(2, 2);
  ring.push(3, 3);
  ring.newest().value = 30;
  EXPECT_EQ(ring.from_newest(0).value, 30);
  EXPECT_EQ(ring.from_newest(1).value, 2);
}

TEST(TimestampedRing, FirstAfterFindsTheOldestLaterEntry) {
  TimestampedRing<int, 4> ring;
  EXPECT_EQ(ring.first_after(0), 0U);
  for (int i = 1; i <= 6; ++i) {
    ring.push(std::int64_t{10} * i, i);  // keeps t = 30, 40, 50, 60 (wrapped)
  }
  EXPECT_EQ(ring.first_after(29), 0U);
  EXPECT_EQ(ring.first_after(30), 1U);  // at t is not after t
  EXPECT_EQ(ring.first_after(45), 2U);
  EXPECT_EQ(ring.from_oldest(ring.first_after(45)).value, 5);
  EXPECT_EQ(ring.first_after(60), 4U);  // none later: size()
}

TEST(TimestampedRing, PopOldestRemovesOneAcrossTheWrapWithoutCountingAnOverwrite) {
  TimestampedRing<int, 3> ring;
  for (int i = 1; i <= 4; ++i) {
    ring.push(i, i);  // 2, 3, 4 (one overwrite)
  }
  ring.pop_oldest();
  EXPECT_EQ(ring.size(), 2U);
  EXPECT_EQ(ring.oldest().value, 3);
  EXPECT_EQ(ring.overwrites(), 1U);
  ring.push(5, 5);
  ring.push(6, 6);  // full again: 3 4 5, then 4 5 6
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{4, 5, 6}));
  EXPECT_EQ(ring.overwrites(), 2U);
}

TEST(TimestampedRing, PopNewestTakesBackTheLastPushAcrossTheWrap) {
  TimestampedRing<int, 3> ring;
  for (int i = 1; i <= 4; ++i) {
    ring.push(i, i);  // 2, 3, 4 (one overwrite; the newest sits at index 0)
  }
  ring.pop_newest();
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(ring.newest().value, 3);
  ring.push(7, 7);  // takes the freed slot: no overwrite
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{2, 3, 7}));
  EXPECT_EQ(ring.overwrites(), 1U);
  ring.pop_newest();
  ring.pop_newest();
  ring.pop_newest();
  EXPECT_TRUE(ring.empty());
}

TEST(TimestampedRing, DropBeforeRemovesOnlyEarlierEntries) {
  TimestampedRing<int, 4> ring;
  for (int i = 1; i <= 5; ++i) {
    ring.push(std::int64_t{10} * i, i);  // 20 30 40 50
  }
  EXPECT_EQ(ring.drop_before(20), 0U);  // at t is kept
  EXPECT_EQ(ring.drop_before(35), 2U);
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{40, 50}));
  EXPECT_EQ(ring.drop_before(1000), 2U);
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.drop_before(1000), 0U);
}

TEST(TimestampedRing, KeepFromKeepsTheNewestAtOrBeforeTimeAndNeverEmpties) {
  TimestampedRing<int, 8> ring;
  for (int i = 1; i <= 5; ++i) {
    ring.push(std::int64_t{10} * i, i);  // 10 .. 50
  }
  EXPECT_EQ(ring.keep_from(5), 0U);   // every entry later: nothing to interpolate from, kept
  EXPECT_EQ(ring.keep_from(10), 0U);  // the oldest is already the newest at or before 10
  EXPECT_EQ(ring.keep_from(20), 1U);  // an entry at t is the newest at or before t
  EXPECT_EQ(ring.oldest().t_ns, 20);
  EXPECT_EQ(ring.keep_from(35), 1U);  // 30 is the newest at or before 35
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{30, 40, 50}));
  EXPECT_EQ(ring.keep_from(1000), 2U);  // the newest stays
  EXPECT_EQ(times_oldest_first(ring), (std::vector<std::int64_t>{50}));
}

/// The reference model: a deque trimmed to the capacity, overwrites counted by hand.
struct Reference {
  std::deque<std::pair<std::int64_t, int>> entries;
  std::uint64_t overwrites = 0;
  std::size_t capacity = 0;

  void push(std::int64_t t, int v) {
    if (entries.size() == capacity) {
      entries.pop_front();
      ++overwrites;
    }
    entries.emplace_back(t, v);
  }
  const std::pair<std::int64_t, int>* at_or_before(std::int64_t t) const {
    for (auto it = entries.rbegin(); it != entries.rend(); ++it) {
      if (it->first <= t) {
        return &*it;
      }
    }
    return nullptr;
  }
};

template <std::size_t N>
void check_against_reference(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  TimestampedRing<int, N> ring;
  Reference ref{{}, 0, N};
  std::int64_t t = 0;
  for (int step = 0; step < 2'000; ++step) {
    const auto op = rng() % 20;
    if (op == 0) {
      ring.clear();
      ref.entries.clear();
    } else if (op == 1 && !ref.entries.empty()) {
      ring.pop_oldest();
      ref.entries.pop_front();
    } else if (op == 2) {
      const std::int64_t cut = t - static_cast<std::int64_t>(rng() % (N + 2));
      std::size_t want = 0;
      while (!ref.entries.empty() && ref.entries.front().first < cut) {
        ref.entries.pop_front();
        ++want;
      }
      ASSERT_EQ(ring.drop_before(cut), want);
    } else {
      t += static_cast<std::int64_t>(rng() % 3);  // non-decreasing, with repeats
      const int v = static_cast<int>(rng() % 1'000);
      ring.push(t, v);
      ref.push(t, v);
    }
    ASSERT_EQ(ring.size(), ref.entries.size());
    ASSERT_EQ(ring.overwrites(), ref.overwrites);
    std::size_t i = 0;
    for (const auto& e : ring) {
      ASSERT_EQ(e.t_ns, ref.entries[i].first);
      ASSERT_EQ(e.value, ref.entries[i].second);
      ++i;
    }
    for (std::size_t k = 0; k < ring.size(); ++k) {
      ASSERT_EQ(ring.from_newest(k).value, ref.entries[ref.entries.size() - 1 - k].second);
    }
    const std::int64_t query = t - static_cast<std::int64_t>(rng() % (2 * N + 4)) + 1;
    const auto* got = ring.newest_at_or_before(query);
    const auto* want = ref.at_or_before(query);
    ASSERT_EQ(got == nullptr, want == nullptr) << "query " << query;
    if (want != nullptr) {
      ASSERT_EQ(got->t_ns, want->first);
      ASSERT_EQ(got->value, want->second);
    }
    std::size_t after = 0;
    while (after < ref.entries.size() && ref.entries[after].first <= query) {
      ++after;
    }
    ASSERT_EQ(ring.first_after(query), after) << "query " << query;
  }
}

TEST(TimestampedRing, MatchesDequeReferenceOverRandomPushesPopsClearsAndLookups) {
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    check_against_reference<1>(seed);
    check_against_reference<3>(seed);
    check_against_reference<16>(seed);
    check_against_reference<64>(seed);
  }
}

}  // namespace
}  // namespace auv::control
