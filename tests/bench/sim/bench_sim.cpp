// Plant and lock-step scenario throughput. Counters:
//   sim_s      simulated seconds per wall-clock second (the real-time factor)
//   rk4_steps  RK4 inner steps per wall-clock second
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "auv/sim/measurement.hpp"
#include "auv/sim/output.hpp"
#include "auv/sim/plant.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace {

using auv::control::Vec4;

// One control period of the plant: ceil(Ts / 1 ms) RK4 steps with the force held.
void BM_PlantAdvanceOnePeriod(benchmark::State& state) {
  const double ts = static_cast<double>(state.range(0)) * 1e-3;
  auv::sim::DisturbanceConfig dist;
  dist.enabled = true;
  dist.start_s = 0.0;
  auv::sim::PlantState s0;
  s0.body_vel = Vec4(1.0, 0.3, 0.5, 0.2);
  auv::sim::Plant plant(auv::control::VehicleParams{}, dist, 1e-3, s0);
  const Vec4 force(120.0, -40.0, 80.0, 10.0);
  double t = 0.0;
  for (auto _ : state) {
    plant.advance(force, t, ts);
    t += ts;
    if (t > 1000.0) {  // keep the state in a realistic range
      plant.set_state(s0);
      t = 0.0;
    }
    benchmark::DoNotOptimize(plant.state());
  }
  const auto periods = static_cast<double>(state.iterations());
  state.counters["sim_s"] = benchmark::Counter(periods * ts, benchmark::Counter::kIsRate);
  state.counters["rk4_steps"] =
      benchmark::Counter(static_cast<double>(plant.inner_steps()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PlantAdvanceOnePeriod)->Arg(50)->Arg(100)->Unit(benchmark::kMicrosecond);

// A whole scenario as `auv-sim run --no-plots` does it: load, four controllers in lock-step,
// metrics, and timeseries.csv + metrics.json + metrics.md written to a temporary folder.
void BM_ScenarioLockStepWithOutputs(benchmark::State& state) {
  const std::string path = std::string(AUV_SIM_SCENARIO_DIR) + "/spiral_disturbed_ts50.toml";
  std::string dir = (std::filesystem::temp_directory_path() / "bench_sim_XXXXXX").string();
  if (::mkdtemp(dir.data()) == nullptr) {
    state.SkipWithError("mkdtemp failed");
    return;
  }
  double simulated_s = 0.0;
  for (auto _ : state) {
    const auv::sim::ScenarioLoad load = auv::sim::load_scenario_file(path, {});
    if (!load.config) {
      state.SkipWithError(load.error.c_str());
      break;
    }
    auv::sim::IdealMeasurement meas;
    const auv::sim::ScenarioRun run = auv::sim::run_scenario(*load.config, meas);
    const auto metrics = auv::sim::compute_metrics(*load.config, run);
    const std::string err = auv::sim::write_results(dir, *load.config, run, metrics);
    if (!err.empty()) {
      state.SkipWithError(err.c_str());
      break;
    }
    simulated_s += load.config->sim.duration_s * static_cast<double>(run.runs.size());
  }
  state.counters["sim_s"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}
BENCHMARK(BM_ScenarioLockStepWithOutputs)->Unit(benchmark::kMillisecond);

}  // namespace
