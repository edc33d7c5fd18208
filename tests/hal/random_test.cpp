// The OS entropy source (auv/hal/random.hpp).
#include "auv/hal/random.hpp"

#include <gtest/gtest.h>

namespace {

TEST(Nonces, OsRandomGivesDistinctValues) {
  const auto a = auv::hal::random_u64();
  const auto b = auv::hal::random_u64();
  ASSERT_TRUE(a.has_value());
  ASSERT_TRUE(b.has_value());
  EXPECT_NE(*a, *b);
}

}  // namespace
