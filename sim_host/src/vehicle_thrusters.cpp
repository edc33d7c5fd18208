#include "auv/sim/vehicle_thrusters.hpp"

#include <algorithm>
#include <vector>

#include "auv/sim/measurement.hpp"

namespace auv::sim {

ThrusterSet thruster_set(const vehicle::AllocationConfig& geometry,
                         const vehicle::ThrusterNames& names, const std::string& source) {
  const vehicle::ThrustAllocator allocator(geometry);
  ThrusterSet set;
  set.source = source;
  const auto n = static_cast<Eigen::Index>(allocator.count());
  set.pseudo_inverse = allocator.pseudo_inverse();
  set.max_thrust_n.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    set.max_thrust_n(i) = geometry.thrusters[u].max_thrust_n;
    set.names.push_back(names[u].empty() ? "thruster" + std::to_string(u) : names[u]);
  }
  return set;
}

DirectLoopResult run_direct_loop(const ScenarioConfig& scenario,
                                 const control::ControllerConfig& controller) {
  DirectLoopResult out;
  control::ControllerConfig cfg = controller;
  cfg.dt_s = scenario.sim.sample_period_s;
  const control::ConfigError err = control::validate(cfg);
  if (err != control::ConfigError::kOk) {
    out.error = "the controller at the scenario's Ts is refused by control::validate: " +
                std::string(control::to_string(err));
    return out;
  }
  IdealMeasurement measurement;
  const ScenarioRun run = run_scenario_with(scenario, {cfg}, measurement);
  out.metrics = compute_metrics(scenario, run).front();
  out.ok = true;
  return out;
}

ScenarioConfig direct_loop_window(const ScenarioConfig& scenario, const double trajectory_start_s) {
  ScenarioConfig c = scenario;
  if (!(trajectory_start_s > 0.0)) {
    return c;
  }
  c.sim.duration_s = std::max(0.0, scenario.sim.duration_s - trajectory_start_s);
  c.disturbance.start_s = std::max(0.0, scenario.disturbance.start_s - trajectory_start_s);
  return c;
}

}  // namespace auv::sim
