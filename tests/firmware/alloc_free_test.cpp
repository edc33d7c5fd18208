// The whole firmware loop (frames decoded in, controller, allocation, setpoints and telemetry
// encoded out) allocates nothing after start-up: in the lock-step harness, through
// LoggingCanBus with the frame log's ring and its writer, and in real time through
// run_realtime itself with --log's logger thread running.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "auv/firmware/core/vehicle_core.hpp"
#include "auv/firmware/drivers/realtime.hpp"
#include "auv/firmware/estimation/fusion_horizon.hpp"
#include "auv/firmware/estimation/nav_filter.hpp"
#include "auv/firmware/estimation/thruster_model.hpp"
#include "auv/hal/candump_log.hpp"
#include "auv/hal/log_thread.hpp"
#include "auv/vehicle/allocation.hpp"
#include "loop_harness.hpp"
#include "realtime_feed.hpp"

namespace {

using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
using auv::firmware::test::shipped_config;
namespace proto = auv::proto;

// The counter itself works: a deliberate allocation is seen (so a zero below means something).
TEST(FirmwareAllocFree, CounterSeesADeliberateAllocation) {
  auv::test::AllocationScope scope;
  auto p = std::make_unique<std::vector<int>>(100);
  EXPECT_GE(scope.allocations(), 2U);
  EXPECT_EQ(p->size(), 100U);
}

// Every saturation strategy allocates nothing per call, saturated or not (group_scale's group
// factors live in a fixed array).
TEST(FirmwareAllocFree, EverySaturationStrategyIsAllocationFree) {
  for (const auv::vehicle::SaturationStrategy strategy :
       {auv::vehicle::SaturationStrategy::kScale, auv::vehicle::SaturationStrategy::kClip,
        auv::vehicle::SaturationStrategy::kGroupScale}) {
    auv::vehicle::AllocationConfig cfg = auv::vehicle::cyclops_default_allocation(100.0);
    cfg.saturation = strategy;
    const auv::vehicle::ThrustAllocator alloc(cfg);
    double sum_n = 0.0;
    auv::test::AllocationScope scope;
    for (int i = 0; i < 1000; ++i) {
      const auto r = alloc.allocate(auv::control::Vec4(400.0 + i, 100.0, 300.0, 20.0));
      sum_n += r.achieved.sum();
    }
    EXPECT_EQ(scope.allocations(), 0U) << "strategy " << static_cast<int>(strategy);
    EXPECT_GT(sum_n, 0.0);
  }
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

// The thruster lag identification (both banks: telemetry and acceleration) and the capped lead,
// 10,000 periods with telemetry every other one: zero allocations.
TEST(FirmwareAllocFree, ThrusterLagIdentificationAllocatesNothing) {
  auv::firmware::ThrustAllocator alloc(auv::vehicle::cyclops_default_allocation(1500.0));
  auv::firmware::ThrusterModelConfig cfg;
  cfg.lag_compensation = true;
  auv::firmware::ThrusterModel model(cfg, alloc, 0.05);
  auv::firmware::ThrustVec plant = auv::firmware::ThrustVec::Zero(8);
  auv::firmware::ThrustVec a = plant;
  auv::test::AllocationScope scope;
  for (int step = 0; step < 10'000; ++step) {
    const auv::firmware::TimeNs now = static_cast<auv::firmware::TimeNs>(step) * 50'000'000;
    if (step % 2 == 0) {
      for (std::size_t k = 0; k < 8; ++k)
        model.on_telemetry(k, plant(static_cast<Eigen::Index>(k)), true, now);
    }
    model.observe_acceleration(alloc.matrix() * plant, auv::control::Vec4::Zero(), step > 0, now);
    for (Eigen::Index k = 0; k < 8; ++k)
      a(k) = 200.0 * std::sin(0.1 * step + static_cast<double>(k));
    const auv::firmware::ThrustVec sp = model.compensate(a, now);
    (void)model.apply(sp, now);
    plant = sp + (plant - sp) * 0.5;
  }
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_TRUE(model.estimate(auv::firmware::LagGroup::kHorizontal).identified);
}

// The same with the shipped config: the navigation filter (its rings, fusion and output
// predictor) and the thruster lag model run every tick, and still nothing is allocated.
TEST(FirmwareAllocFree, NavigationFilterTicksAllocateNothing) {
  LoopBench b(shipped_config());
  ASSERT_TRUE(arm_and_start(b, 12));  // the shipped 400 ms horizon: initialised after ~8 steps
  ASSERT_TRUE(b.loop().front_end().nav_filter().initialised());
  const auto fused_before = b.loop().front_end().nav_filter().counters().fused[0];
  const TickRun r = run_ticks(b);
  EXPECT_EQ(r.allocations, 0U);
  EXPECT_EQ(r.synced, 10'000);
  EXPECT_EQ(b.loop().last().mode, auv::firmware::Mode::kArmed);
  EXPECT_GE(b.loop().front_end().nav_filter().counters().fused[0], fused_before + 9'000U);
}

// The navigation filter at the worst case the loader admits (the longest horizon at 200 Hz,
// Ts = 50 ms: 1210 ms, every sensor at 200 Hz without latency, so every ring holds a whole
// horizon): 2,000 periods of fusion and output prediction allocate nothing and overflow nothing.
TEST(FirmwareAllocFree, NavigationFilterAtTheLongestHorizonAllocatesNothing) {
  auv::firmware::NavFilterConfig cfg;
  cfg.imu_max_rate_hz = 200.0;
  cfg.fusion_delay_ms = auv::firmware::max_fusion_delay_ms(cfg.imu_max_rate_hz, 50.0);
  ASSERT_TRUE(auv::firmware::nav_config_error(cfg, 0.05).empty());
  auv::firmware::NavFilter f(cfg, 0.05);
  constexpr auv::firmware::TimeNs kSampleNs = 5'000'000;  // 200 Hz
  auv::firmware::TimeNs t = 0;
  const auto period = [&](auv::firmware::TimeNs now) {
    for (; t <= now; t += kSampleNs) {
      const double ts = static_cast<double>(t) * 1e-9;
      f.on_gyro(t, 0.0, now);
      f.on_accel(t, Eigen::Vector3d(-4.0 * std::sin(2.0 * ts), -4.0 * std::cos(2.0 * ts), 0.0),
                 now);
      f.on_heading(t, 0.0, now);
      f.on_depth(t, 0.5 * ts, now);
      f.on_dvl(t, Eigen::Vector3d(2.0 * std::cos(2.0 * ts), -2.0 * std::sin(2.0 * ts), 0.5), now);
      f.on_position(t, std::sin(2.0 * ts), std::cos(2.0 * ts) - 1.0, now);
    }
    return f.step(now);
  };
  auv::firmware::TimeNs now = 0;
  for (int k = 0; k < 100; ++k) {  // initialise and fill the rings outside the scope
    now += 50'000'000;
    (void)period(now);
  }
  ASSERT_TRUE(f.initialised());
  auv::test::AllocationScope scope;
  for (int k = 0; k < 2'000; ++k) {
    now += 50'000'000;
    (void)period(now);
  }
  EXPECT_EQ(scope.allocations(), 0U);
  const auv::firmware::NavCounters& c = f.counters();
  EXPECT_EQ(c.imu_overflow, 0U);
  for (std::size_t a = 0; a < auv::firmware::kNavAidCount; ++a) {
    EXPECT_EQ(c.overflow[a], 0U) << a;
    EXPECT_EQ(c.rejected_late[a], 0U) << a;
  }
  EXPECT_GT(c.fused[0], 20'000U);
}

std::size_t count_lines(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) {
    return 0;
  }
  std::size_t n = 0;
  for (int c = 0; (c = std::fgetc(f)) != EOF;) {
    n += c == '\n' ? 1U : 0U;
  }
  std::fclose(f);
  return n;
}

// The vehicle core alone (typed samples and commands in, no frames): 10,000 armed, tracking
// steps with the shipped navigation filter allocate nothing.
TEST(FirmwareAllocFree, VehicleCoreStepsAllocateNothing) {
  const auv::firmware::FirmwareConfig cfg = shipped_config();
  auv::firmware::VehicleCore core(cfg);
  auv::firmware::CoreInputs in;
  const auv::firmware::TimeNs period_ns = auv::hal::ms_to_ns(cfg.loop.period_ms);
  auv::firmware::TimeNs now = 0;
  const auto step = [&]() -> const auv::firmware::CoreOutputs& {
    in.push_sample(auv::firmware::AhrsSample{now, 0.1, 0.0, true});
    in.push_sample(auv::firmware::AhrsMotionSample{now, 0.0, 0.0, 0.0, true});
    in.push_sample(auv::firmware::DepthSample{now, 1.0, true});
    in.push_sample(auv::firmware::DvlSample{now, 0.0, 0.0, 0.0, true, false});
    in.push_sample(auv::firmware::PositionFix{now, 0.0, 0.0, true});
    in.push_sample(auv::firmware::HeartbeatSeen{auv::firmware::PeerNode::kSimulator});
    const auv::firmware::CoreOutputs& out = core.step(in, now);
    in.clear();
    now += period_ns;
    return out;
  };
  for (int i = 0; i < 20; ++i) {
    (void)step();
  }
  in.push_command(proto::Command{proto::CommandCode::kArm, 0, 0, 0, 0});
  const auv::firmware::CoreOutputs& challenge = step();
  ASSERT_EQ(challenge.reply_count, 1U);
  ASSERT_EQ(challenge.replies[0].outcome, proto::CommandOutcome::kChallenge);
  in.push_command(
      proto::Command{proto::CommandCode::kArmConfirm, 0, 0, challenge.replies[0].nonce, 0});
  ASSERT_EQ(step().mode, auv::firmware::Mode::kArmed);
  in.push_command(proto::Command{proto::CommandCode::kStartTrajectory, 0, 0, 0, 0});
  ASSERT_TRUE(step().tracking);

  auv::test::AllocationScope scope;
  int tracking = 0;
  for (int i = 0; i < 10'000; ++i) {
    tracking += step().tracking ? 1 : 0;
  }
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_EQ(tracking, 10'000);
}

// LoggingCanBus in its real-time form: 10,000 sends and receives through the FrameLog ring, and
// the consumer's drains (formatting and writing candump lines): zero allocations on both sides.
TEST(FirmwareAllocFree, LoggingBusAndFrameLogDrainAllocateNothing) {
  const std::string path = ::testing::TempDir() + "alloc_logging_bus.log";
  auv::hal::VirtualBusConfig vcfg;
  vcfg.max_nodes = 2;
  auv::hal::VirtualBus bus(vcfg);
  auv::hal::VirtualBusNode* a = bus.attach();
  auv::hal::VirtualBusNode* b = bus.attach();
  auv::hal::CandumpWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(path, error)) << error;
  auto log = std::make_unique<auv::hal::FrameLog>(writer, "vcan0");
  auv::hal::LoggingCanBus logged(*a, *log, 1'700'000'000'000'000'000LL, auv::hal::TxStamp::kClock);
  auv::proto::CanFrame f{};
  f.id = 0x123;
  f.len = 8;
  auv::hal::RxFrame rx{};
  std::uint64_t allocations = 0;
  {
    auv::test::AllocationScope scope;
    for (int i = 0; i < 10'000; ++i) {
      f.data[0] = static_cast<std::uint8_t>(i);
      bus.set_time_ns(std::int64_t{i} * 1000);
      (void)logged.send(f);  // logged: sent
      (void)b->send(f);
      (void)logged.receive(rx);  // logged: received
      (void)b->receive(rx);
      if (i % 100 == 99) {
        (void)log->drain();
      }
    }
    allocations = scope.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(log->dropped(), 0U);
  EXPECT_EQ(log->drained(), 20'000U);
  writer.close();
  EXPECT_EQ(count_lines(path), 20'000U);
  EXPECT_EQ(writer.write_errors(), 0U);
  std::remove(path.c_str());
}

// run_realtime itself, with --log on: the loop on the real clock over an in-process link, fed by
// a sensor thread, through LoggingCanBus into the frame log ring, drained to a file by a running
// LogThread. Armed and tracking with the navigation filter for 150 periods of 20 ms: zero
// allocations in the whole process (loop, feeder and logger threads), no frame dropped, every
// frame on disk.
TEST(FirmwareAllocFree, RealtimeLoopWithFrameLogAllocatesNothing) {
  const std::string path = ::testing::TempDir() + "alloc_realtime.log";
  auv::firmware::FirmwareConfig cfg = shipped_config();
  cfg.loop.period_ms = 20.0;
  const auv::firmware::TimeNs period_ns = 20'000'000;
  auto link = std::make_unique<auv::firmware::test::RingLink>();
  auv::hal::CandumpWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(path, error)) << error;
  auto log = std::make_unique<auv::hal::FrameLog>(writer, "vcan0");
  auv::hal::LoggingCanBus logged(link->firmware, *log,
                                 auv::hal::realtime_ns() - auv::hal::monotonic_ns(),
                                 auv::hal::TxStamp::kClock);
  auv::hal::LogThread log_thread;
  ASSERT_TRUE(log_thread.add_drain([&log] { (void)log->drain(); }));
  ASSERT_TRUE(log_thread.start(error)) << error;
  auto loop = std::make_unique<auv::firmware::CanAdapter>(cfg, logged);
  auv::firmware::test::SensorFeeder feeder(link->vehicle, period_ns, 8);
  feeder.start();
  std::atomic<bool> stop{false};
  auto acc = std::make_unique<auv::firmware::TimingAccumulator>();

  // Start-up (outside the count): arm, start, the filter initialised; in chunks of 20 periods
  // up to 10 s, since a stall of this shared machine can delay the arming.
  std::uint64_t warmup_periods = 0;
  while (warmup_periods < 500 &&
         !(loop->last().mode == auv::firmware::Mode::kArmed && feeder.setpoint_frames() > 0 &&
           loop->front_end().nav_filter().initialised())) {
    auv::firmware::run_realtime(*loop, period_ns, stop, 20, *acc);
    warmup_periods += 20;
  }
  ASSERT_EQ(loop->last().mode, auv::firmware::Mode::kArmed);
  ASSERT_TRUE(loop->front_end().nav_filter().initialised());
  const auto fused_before = loop->front_end().nav_filter().counters().fused[0];
  const auto steps_before = loop->counters().steps;
  const auto armed_frames_before = feeder.armed_setpoint_frames();

  std::uint64_t allocations = 0;
  {
    auv::test::AllocationScope scope;
    auv::firmware::run_realtime(*loop, period_ns, stop, 150, *acc);
    allocations = scope.allocations();
  }
  feeder.stop();
  log_thread.stop();
  EXPECT_EQ(allocations, 0U);
  // Armed for (nearly) the whole counted run: >= 100 of its 150 periods' setpoints (3 frames
  // each) said armed, whatever a stall of the machine did to the rest.
  EXPECT_GE(feeder.armed_setpoint_frames() - armed_frames_before, 300U);
  EXPECT_EQ(loop->counters().steps, steps_before + 150U);
  EXPECT_EQ(acc->stats().periods, warmup_periods + 150U);
  EXPECT_EQ(acc->compute_histogram().count(), warmup_periods + 150U);
  EXPECT_GE(loop->front_end().nav_filter().counters().fused[0], fused_before + 100U);
  EXPECT_GT(feeder.setpoint_frames(), 100U);
  EXPECT_EQ(feeder.send_failures(), 0U);
  EXPECT_EQ(log->dropped(), 0U);
  EXPECT_GT(log->drained(), 150U * 7U);  // every period: >= 6 frames in, setpoints out
  writer.close();
  EXPECT_EQ(writer.write_errors(), 0U);
  EXPECT_EQ(count_lines(path), log->drained());
  std::remove(path.c_str());
}

}  // namespace
