// Firmware timing figures (docs/firmware.md, "Measured"):
//   BM_LoopTickCompute      poll() + step() of one period, armed and tracking, with the period's
//                           sensor, heartbeat and Sync frames waiting (target < 10 us);
//   BM_SensorToSetpoint     a sensor frame sent on the virtual bus -> the first setpoint frame of
//                           the resulting step received on the other node (target < 50 us);
//   BM_AllocationOnly       the thrust allocation alone (pseudo-inverse product + saturation).
// Manual timing around exactly the measured span; frame generation outside it.
#include <benchmark/benchmark.h>

#include <chrono>

#include "auv/firmware/allocation.hpp"
#include "loop_harness.hpp"

namespace {

using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
namespace proto = auv::hal::proto;
using Clock = std::chrono::steady_clock;

/// A bench armed and tracking the default spiral.
void arm(LoopBench& b) {
  for (int i = 0; i < 3; ++i)
    b.healthy_step();
  b.send_command(proto::CommandCode::kArm);
  b.healthy_step();
  b.send_command(proto::CommandCode::kStartTrajectory);
  b.healthy_step();
}

void BM_LoopTickCompute(benchmark::State& state) {
  LoopBench b(default_config());
  arm(b);
  for (auto _ : state) {
    b.send_sensors();
    b.send_heartbeat();
    const auto t0 = Clock::now();
    const bool synced = b.step_firmware_only();
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(synced);
    b.drain_vehicle();
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  state.counters["mode_armed"] = b.loop().last().mode == auv::firmware::Mode::kArmed ? 1 : 0;
}
BENCHMARK(BM_LoopTickCompute)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_SensorToSetpoint(benchmark::State& state) {
  LoopBench b(default_config());
  arm(b);
  for (auto _ : state) {
    b.send_heartbeat();
    const auto t0 = Clock::now();
    b.send_sensors();
    const bool synced = b.step_firmware_only();
    const bool got = b.receive_first_setpoint();
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(synced && got);
    b.drain_vehicle();
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
}
BENCHMARK(BM_SensorToSetpoint)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_AllocationOnly(benchmark::State& state) {
  const auv::firmware::ThrustAllocator alloc(auv::firmware::cyclops_default_allocation(300.0));
  auv::control::Vec4 f(120.0, -80.0, 40.0, 15.0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(f);
    const auto r = alloc.allocate(f);
    benchmark::DoNotOptimize(r.achieved);
  }
}
BENCHMARK(BM_AllocationOnly);

}  // namespace

BENCHMARK_MAIN();
