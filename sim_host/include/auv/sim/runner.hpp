// Lock-step scenario runner and its metrics. For each selected controller the runner simulates
// the scenario from the same initial state: at every sampling instant t_k = k Ts it measures the
// plant, evaluates the reference, runs exactly one controller update and then advances the plant
// over [t_k, t_k + Ts] with that force held. No threads, no clocks in the loop: the same inputs
// give the same numbers bit for bit.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "auv/control/controller.hpp"
#include "auv/control/types.hpp"
#include "auv/sim/measurement.hpp"
#include "auv/sim/plant.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim {

/// One sampling instant of one controller run. All values are at t_k, before the plant advances.
struct StepRecord {
  PlantState truth{};                           ///< true state (pose psi unwrapped)
  control::Vec4 error = control::Vec4::Zero();  ///< zeta1_d - true pose, yaw wrapped
  control::Vec4 sigma = control::Vec4::Zero();  ///< controller's sliding variable
  control::Vec4 force = control::Vec4::Zero();  ///< force applied over [t_k, t_k + Ts]
  control::Vec4 tde = control::Vec4::Zero();    ///< Delta * Hhat inside force (GSTA+TDE only)
  bool valid = true;                            ///< ControlOutput::valid
};

struct ControllerRun {
  control::ControllerKind kind{};
  std::vector<StepRecord> steps;      ///< one per time sample; NaN rows after divergence
  std::uint64_t invalid_outputs = 0;  ///< updates that returned valid == false
  std::uint64_t inner_steps = 0;      ///< RK4 steps taken
  bool diverged = false;              ///< state became non-finite or left the bound below
  double diverged_at_s = 0.0;
  double wall_time_s = 0.0;  ///< host time of this run (not part of deterministic output)
};

struct ScenarioRun {
  std::vector<double> time_s;                       ///< t_k = k Ts
  std::vector<control::ReferenceSample> reference;  ///< zeta1_d and derivatives at t_k
  std::vector<ControllerRun> runs;                  ///< in the order of sim.controllers
};

/// |position| above this (m) counts as divergence and stops that controller's run.
inline constexpr double kDivergencePositionM = 1.0e4;

/// Number of samples: floor(duration / Ts + 1e-9) + 1, at most kMaxSamples (1 for a NaN or
/// negative ratio).
std::size_t sample_count(const SimSettings& sim);

/// Runs every controller of scenario.sim.controllers. `measurement` is reset before each run.
ScenarioRun run_scenario(const ScenarioConfig& scenario, MeasurementModel& measurement);
/// The same with explicit controller configs (one run each, in this order) instead of
/// controller_config(scenario, kind) for each of sim.controllers; scenario.sim.controllers is not
/// used. Precondition: every config passes control::validate().
ScenarioRun run_scenario_with(const ScenarioConfig& scenario,
                              const std::vector<control::ControllerConfig>& controllers,
                              MeasurementModel& measurement);

/// Metrics of one axis over the windows of docs/simulator.md ("Metrics").
struct AxisMetrics {
  double rms_error_after_transient = 0.0;
  double max_error_after_transient = 0.0;    ///< max |e|
  double rms_error_after_disturbance = 0.0;  ///< NaN when the scenario has no disturbance
  double max_error_after_disturbance = 0.0;  ///< NaN when the scenario has no disturbance
  double control_tv_per_s = 0.0;             ///< sum |F_k - F_k-1| / window length, after transient
  double control_rms = 0.0;                  ///< RMS force (N or N m) after transient
};

struct ControllerMetrics {
  control::ControllerKind kind{};
  std::array<AxisMetrics, 4> axes{};
  double position_rms_after_transient_m = 0.0;  ///< sqrt(mean(ex^2 + ey^2 + ez^2))
  double position_max_after_transient_m = 0.0;  ///< max sqrt(ex^2 + ey^2 + ez^2)
  double position_rms_after_disturbance_m = 0.0;
  double position_max_after_disturbance_m = 0.0;
  bool diverged = false;
  double diverged_at_s = 0.0;
  std::uint64_t invalid_outputs = 0;
};

std::vector<ControllerMetrics> compute_metrics(const ScenarioConfig& scenario,
                                               const ScenarioRun& run);

}  // namespace auv::sim
