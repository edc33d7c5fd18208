// Timings of one TrackingController::update() per law and of sample_trajectory().
// Run: build/<dir>/tests/bench/control/bench_control   (figures in docs/control.md)
#include <benchmark/benchmark.h>

#include "auv/control/reference.hpp"
#include "auv/control/tracking_controller.hpp"
#include "bench_inputs.hpp"

namespace {

using auv::control::ControllerKind;

template <ControllerKind kKind>
void BM_Update(benchmark::State& state) {
  static auv::bench::RecordedInputs inputs;
  auv::bench::record_inputs(kKind, inputs);
  auv::control::TrackingController c(auv::bench::bench_config(kKind));
  std::size_t k = 0;
  for (auto _ : state) {
    const auv::control::ControlOutput out = c.update(inputs.ref[k], inputs.state[k]);
    benchmark::DoNotOptimize(out);
    k = (k + 1U) % auv::bench::kRecordedSteps;
    if (k == 0) {
      c.reset();  // replay the recorded closed loop from its start (1 call in 1024)
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Update<ControllerKind::kFullModelGsta>)->Name("BM_Update/full_model");
BENCHMARK(BM_Update<ControllerKind::kNominalGsta>)->Name("BM_Update/nominal_gsta");
BENCHMARK(BM_Update<ControllerKind::kGstaTde>)->Name("BM_Update/gsta_tde");
BENCHMARK(BM_Update<ControllerKind::kPid>)->Name("BM_Update/pid");

void BM_SampleTrajectory(benchmark::State& state) {
  auv::control::TrajectoryConfig traj;
  traj.kind = static_cast<auv::control::TrajectoryKind>(state.range(0));
  traj.spiral.heading_mode = static_cast<auv::control::HeadingMode>(state.range(1));
  double t = 0.0;
  for (auto _ : state) {
    const auv::control::ReferenceSample r = auv::control::sample_trajectory(traj, t);
    benchmark::DoNotOptimize(r);
    t += 0.05;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SampleTrajectory)
    ->ArgNames({"kind", "heading"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0});

}  // namespace

BENCHMARK_MAIN();
