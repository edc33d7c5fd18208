// The whole firmware loop (frames decoded in, controller, allocation, setpoints and telemetry
// encoded out) allocates nothing after start-up.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "alloc_counter.hpp"
#include "loop_harness.hpp"

namespace {

using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
using auv::firmware::test::shipped_config;
namespace proto = auv::hal::proto;

// The counter itself works: a deliberate allocation is seen (so a zero below means something).
TEST(FirmwareAllocFree, CounterSeesADeliberateAllocation) {
  auv::test::AllocationScope scope;
  auto p = std::make_unique<std::vector<int>>(100);
  EXPECT_GE(scope.allocations(), 2U);
  EXPECT_EQ(p->size(), 100U);
}

// 10,000 ticks of the loop while armed and tracking, every sensor and telemetry frame included:
// zero allocations.
TEST(FirmwareAllocFree, TenThousandLoopTicksAllocateNothing) {
  LoopBench b(default_config());
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(b.healthy_step());
  b.send_command(proto::CommandCode::kArm);
  ASSERT_TRUE(b.healthy_step());
  b.send_command(proto::CommandCode::kStartTrajectory);
  ASSERT_TRUE(b.healthy_step());
  auv::test::AllocationScope scope;
  int synced = 0;
  for (int i = 0; i < 10'000; ++i) {
    synced += b.healthy_step() ? 1 : 0;
  }
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_EQ(synced, 10'000);
  EXPECT_EQ(b.loop().last().mode, auv::firmware::Mode::kArmed);
  EXPECT_GE(b.loop().counters().steps, 10'000U);
}

// The same with the shipped config: the navigation filter (its rings, fusion and output
// predictor) and the thruster lag model run every tick, and still nothing is allocated.
TEST(FirmwareAllocFree, NavigationFilterTicksAllocateNothing) {
  LoopBench b(shipped_config());
  for (int i = 0; i < 6; ++i)
    ASSERT_TRUE(b.healthy_step());
  b.send_command(proto::CommandCode::kArm);
  ASSERT_TRUE(b.healthy_step());
  b.send_command(proto::CommandCode::kStartTrajectory);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_TRUE(b.loop().front_end().nav_filter().initialised());
  const auto fused_before = b.loop().front_end().nav_filter().counters().fused[0];
  auv::test::AllocationScope scope;
  int synced = 0;
  for (int i = 0; i < 10'000; ++i) {
    synced += b.healthy_step() ? 1 : 0;
  }
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_EQ(synced, 10'000);
  EXPECT_EQ(b.loop().last().mode, auv::firmware::Mode::kArmed);
  EXPECT_GE(b.loop().front_end().nav_filter().counters().fused[0], fused_before + 9'000U);
}

}  // namespace
