// The whole firmware loop (frames decoded in, controller, allocation, setpoints and telemetry
// encoded out) allocates nothing after start-up.
#include <gtest/gtest.h>

#include <cstdint>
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

/// Warm-up steps, then arm and start the trajectory; false when a step missed its Sync.
bool arm_and_start(LoopBench& b, int warmup_steps) {
  bool ok = true;
  for (int i = 0; i < warmup_steps; ++i)
    ok = b.healthy_step() && ok;
  ok = b.arm() && ok;
  ok = b.healthy_step() && ok;
  b.send_command(proto::CommandCode::kStartTrajectory);
  return b.healthy_step() && ok;
}

struct TickRun {
  std::uint64_t allocations = 0;
  int synced = 0;
};

/// 10,000 healthy ticks counted inside one allocation scope.
TickRun run_ticks(LoopBench& b) {
  auv::test::AllocationScope scope;
  TickRun r;
  for (int i = 0; i < 10'000; ++i) {
    r.synced += b.healthy_step() ? 1 : 0;
  }
  r.allocations = scope.allocations();
  return r;
}

// 10,000 ticks of the loop while armed and tracking, every sensor and telemetry frame included:
// zero allocations.
TEST(FirmwareAllocFree, TenThousandLoopTicksAllocateNothing) {
  LoopBench b(default_config());
  ASSERT_TRUE(arm_and_start(b, 3));
  const TickRun r = run_ticks(b);
  EXPECT_EQ(r.allocations, 0U);
  EXPECT_EQ(r.synced, 10'000);
  EXPECT_EQ(b.loop().last().mode, auv::firmware::Mode::kArmed);
  EXPECT_GE(b.loop().counters().steps, 10'000U);
}

// The same with the shipped config: the navigation filter (its rings, fusion and output
// predictor) and the thruster lag model run every tick, and still nothing is allocated.
TEST(FirmwareAllocFree, NavigationFilterTicksAllocateNothing) {
  LoopBench b(shipped_config());
  ASSERT_TRUE(arm_and_start(b, 6));
  ASSERT_TRUE(b.loop().front_end().nav_filter().initialised());
  const auto fused_before = b.loop().front_end().nav_filter().counters().fused[0];
  const TickRun r = run_ticks(b);
  EXPECT_EQ(r.allocations, 0U);
  EXPECT_EQ(r.synced, 10'000);
  EXPECT_EQ(b.loop().last().mode, auv::firmware::Mode::kArmed);
  EXPECT_GE(b.loop().front_end().nav_filter().counters().fused[0], fused_before + 9'000U);
}

}  // namespace
