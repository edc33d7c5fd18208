// Firmware timing figures (docs/firmware.md, "Measured"):
//   BM_LoopTickCompute      poll() + step() of one period, armed and tracking, with the period's
//                           sensor, heartbeat and Sync frames waiting (target < 10 us);
//   BM_SensorToSetpoint     a sensor frame sent on the virtual bus -> the first setpoint frame of
//                           the resulting step received on the other node (target < 50 us);
//   BM_AllocationOnly       the thrust allocation alone (pseudo-inverse product + saturation);
//   BM_LoopTickComputeNavFilter  BM_LoopTickCompute with the shipped config (navigation filter,
//                           thruster lag model);
//   BM_NavFilterPeriod      the navigation filter's work in one 50 ms period of the default
//                           sensor set: 5 AHRS samples (yaw rate, acceleration, heading), one
//                           depth sample, a DVL velocity and a position fix every 6.67 periods
//                           (3 Hz), then step() (target <= 5 us); its argument is the fusion
//                           horizon in ms (150 the former fixed one, 160 the shipped "auto",
//                           250 / 300 / 400 the "auto" horizons of a DVL 150 / 200 / 300 ms late,
//                           450 the longest the tests check): the output predictor re-integrates
//                           the IMU samples of the whole horizon every period.
//   BM_ThrusterModelPeriod/N  the thruster model's work in one period for 8 thrusters
//                           (acceleration observed, telemetry every other period, the lead and
//                           apply()): N = 1 with both lag identifications, N = 0 without, N = 2
//                           without telemetry (the lag fitted to the acceleration every period:
//                           20 models x 4 axes of small constrained least squares).
// Manual timing around exactly the measured span; frame generation outside it.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

#include "auv/firmware/core/allocation.hpp"
#include "auv/firmware/estimation/nav_filter.hpp"
#include "auv/firmware/estimation/thruster_model.hpp"
#include "loop_harness.hpp"

namespace {

using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
using auv::firmware::test::shipped_config;
namespace proto = auv::proto;
using Clock = std::chrono::steady_clock;

/// A bench armed and tracking the default spiral (ten healthy periods first: the shipped trust
/// rule and the navigation filter need a few samples before arming is accepted).
void arm(LoopBench& b) {
  for (int i = 0; i < 10; ++i)
    b.healthy_step();
  b.arm();
  b.healthy_step();
  b.send_command(proto::CommandCode::kStartTrajectory);
  b.healthy_step();
}

/// poll() + step() of armed, tracking periods of a bench built with `cfg`, timed.
void run_loop_ticks(benchmark::State& state, const auv::firmware::FirmwareConfig& cfg) {
  LoopBench b(cfg);
  arm(b);
  if (b.loop().last().mode != auv::firmware::Mode::kArmed) {
    state.SkipWithError("the bench did not arm: the figure would be a disarmed loop's");
    return;
  }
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
  state.counters["nav_initialised"] = b.loop().front_end().nav_filter().initialised() ? 1 : 0;
}

void BM_LoopTickCompute(benchmark::State& state) {
  run_loop_ticks(state, default_config());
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

/// Saturated requests (heave over its limit) under each strategy: arg 0 scale, 1 clip, 2
/// group_scale.
void BM_AllocationSaturated(benchmark::State& state) {
  auv::firmware::AllocationConfig cfg = auv::firmware::cyclops_default_allocation(300.0);
  cfg.saturation = static_cast<auv::firmware::SaturationStrategy>(state.range(0));
  const auv::firmware::ThrustAllocator alloc(cfg);
  auv::control::Vec4 f(120.0, -80.0, 900.0, 15.0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(f);
    const auto r = alloc.allocate(f);
    benchmark::DoNotOptimize(r.achieved);
  }
}
BENCHMARK(BM_AllocationSaturated)->Arg(0)->Arg(1)->Arg(2);

void BM_LoopTickComputeNavFilter(benchmark::State& state) {
  run_loop_ticks(state, shipped_config());
}
BENCHMARK(BM_LoopTickComputeNavFilter)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_NavFilterPeriod(benchmark::State& state) {
  using auv::firmware::TimeNs;
  auv::firmware::NavFilterConfig cfg;
  cfg.fusion_delay_ms = static_cast<double>(state.range(0));
  auv::firmware::NavFilter f(cfg, 0.05);
  constexpr TimeNs kMs = 1'000'000;
  TimeNs now = 0;
  std::int64_t period = 0;
  // A 2 m/s circle (omega 2 rad/s, heading 0), as in the paper's spiral.
  const auto feed = [&](TimeNs t_now) {
    for (int i = 0; i < 5; ++i) {
      const TimeNs t = t_now - 5 * kMs - TimeNs{4 - i} * 10 * kMs;
      const double ts = static_cast<double>(t) * 1e-9;
      f.on_gyro(t, 0.0, t_now);
      // The mean acceleration over the 10 ms since the previous sample (an IMU's delta
      // velocity), so that the DVL's samples agree with the integrated motion and pass the gate.
      const double tp = ts - 0.01;
      f.on_accel(t,
                 Eigen::Vector3d(2.0 * (std::cos(2.0 * ts) - std::cos(2.0 * tp)) / 0.01,
                                 -2.0 * (std::sin(2.0 * ts) - std::sin(2.0 * tp)) / 0.01, 0.0),
                 t_now);
      f.on_heading(t, 0.0, t_now);
    }
    const double td = static_cast<double>(t_now - 10 * kMs) * 1e-9;
    f.on_depth(t_now - 10 * kMs, 0.5 * td, t_now);
    if (period % 20 == 0 || period % 20 == 7 || period % 20 == 13) {
      const TimeNs t = t_now - 60 * kMs;
      const double tv = static_cast<double>(t) * 1e-9;
      f.on_dvl(t, Eigen::Vector3d(2.0 * std::cos(2.0 * tv), -2.0 * std::sin(2.0 * tv), 0.5), t_now);
      f.on_position(t, std::sin(2.0 * tv), std::cos(2.0 * tv) - 1.0, t_now);
    }
  };
  for (int k = 0; k < 40; ++k) {  // initialise and settle outside the measurement
    now += 50 * kMs;
    ++period;
    feed(now);
    benchmark::DoNotOptimize(f.step(now));
  }
  for (auto _ : state) {
    now += 50 * kMs;
    ++period;
    const auto t0 = Clock::now();
    feed(now);
    const auv::firmware::NavOutput out = f.step(now);
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(out);
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  state.counters["nav_ok"] = f.initialised() ? 1 : 0;
  state.counters["dvl_fused"] = static_cast<double>(f.counters().fused[0]);
  state.counters["dvl_gated"] = static_cast<double>(f.counters().rejected_gate[0]);
}
BENCHMARK(BM_NavFilterPeriod)
    ->ArgName("horizon_ms")
    ->Arg(150)
    ->Arg(160)
    ->Arg(250)
    ->Arg(300)
    ->Arg(400)
    ->Arg(450)
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace

void BM_ThrusterModelPeriod(benchmark::State& state) {
  const auv::firmware::ThrustAllocator alloc(auv::firmware::cyclops_default_allocation(1500.0));
  auv::firmware::ThrusterModelConfig cfg;
  cfg.lag_compensation = true;
  cfg.identify = state.range(0) != 0;
  cfg.identify_from_acceleration = state.range(0) != 0;
  cfg.use_telemetry = state.range(0) != 2;
  auv::firmware::ThrusterModel model(cfg, alloc, 0.05);
  auv::firmware::ThrustVec plant = auv::firmware::ThrustVec::Zero(8);
  auv::firmware::ThrustVec a = plant;
  std::int64_t step = 0;
  for (auto _ : state) {
    const auv::firmware::TimeNs now = step * 50'000'000;
    const double t = 0.05 * static_cast<double>(step);
    const auv::control::Vec4 vel(1.0 + 0.3 * std::sin(0.7 * t), 0.5 * std::cos(0.9 * t),
                                 0.2 * std::sin(1.1 * t), 0.3 + 0.1 * std::cos(0.5 * t));
    for (Eigen::Index k = 0; k < 8; ++k)
      a(k) = 200.0 * std::sin(0.1 * static_cast<double>(step) + static_cast<double>(k));
    const auto t0 = Clock::now();
    if (cfg.use_telemetry && step % 2 == 0) {
      for (std::size_t k = 0; k < 8; ++k)
        model.on_telemetry(k, plant(static_cast<Eigen::Index>(k)), true, now);
    }
    model.observe_acceleration(alloc.matrix() * plant, vel, step > 0, now);
    const auv::firmware::ThrustVec sp = model.compensate(a, now);
    const auv::control::Vec4 f = model.apply(sp, now);
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(f);
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
    plant = sp + (plant - sp) * 0.5;
    ++step;
  }
}
BENCHMARK(BM_ThrusterModelPeriod)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
