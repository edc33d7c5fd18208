#include "auv/sim/runner.hpp"

#include <cmath>
#include <limits>
#include <memory>

#include "auv/control/kinematics.hpp"
#include "auv/control/reference.hpp"
#include "auv/control/tracking_controller.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/time.hpp"
#include "auv/sim/error_window.hpp"

namespace auv::sim {

namespace {

using control::Vec4;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool state_ok(const PlantState& s) {
  return s.pose.allFinite() && s.body_vel.allFinite() &&
         s.pose.head<3>().norm() <= kDivergencePositionM;
}

StepRecord nan_record() {
  StepRecord r;
  r.truth.pose = Vec4::Constant(kNaN);
  r.truth.body_vel = Vec4::Constant(kNaN);
  r.error = Vec4::Constant(kNaN);
  r.sigma = Vec4::Constant(kNaN);
  r.force = Vec4::Constant(kNaN);
  r.tde = Vec4::Constant(kNaN);
  r.valid = false;
  return r;
}

ControllerRun run_one(const ScenarioConfig& scenario, const control::ControllerConfig& config,
                      MeasurementModel& measurement, const ScenarioRun& shared) {
  const std::int64_t wall_start_ns = hal::monotonic_ns();
  ControllerRun out;
  out.kind = config.kind;
  out.steps.reserve(shared.time_s.size());
  measurement.reset();
  // The controller holds its TDE history by value; keep it off the stack.
  const auto controller = std::make_unique<control::TrackingController>(config);
  Plant plant(scenario.plant, scenario.disturbance, scenario.sim.inner_step_max_s, scenario.initial,
              scenario.surface);
  const double ts = scenario.sim.sample_period_s;
  for (std::size_t k = 0; k < shared.time_s.size(); ++k) {
    const double t_s = shared.time_s[k];
    if (out.diverged) {
      out.steps.push_back(nan_record());
      continue;
    }
    const PlantState truth = plant.state();
    if (!state_ok(truth)) {
      out.diverged = true;
      out.diverged_at_s = t_s;
      out.steps.push_back(nan_record());
      continue;
    }
    const control::ReferenceSample& ref = shared.reference[k];
    const control::StateEstimate est = measurement.measure(t_s, truth);
    const control::ControlOutput u = controller->update(ref, est);
    if (!u.valid) {
      ++out.invalid_outputs;
    }
    StepRecord rec;
    rec.truth = truth;
    rec.error = ref.pos - truth.pose;
    rec.error[control::kDofYaw] = control::wrap_pi(rec.error[control::kDofYaw]);
    rec.sigma = u.sigma;
    rec.force = u.force;
    rec.tde = u.tde_estimate;
    rec.valid = u.valid;
    out.steps.push_back(rec);
    if (k + 1 < shared.time_s.size()) {
      plant.advance(u.force, t_s, ts);
    }
  }
  out.inner_steps = plant.inner_steps();
  out.wall_time_s = hal::ns_to_s(hal::monotonic_ns() - wall_start_ns);
  return out;
}

using Window = ErrorWindow;

}  // namespace

std::size_t sample_count(const SimSettings& sim) {
  // The scenario loader keeps the count <= kMaxSamples; settings built in code that do not (a
  // NaN, a huge or negative ratio) get at most kMaxSamples too, never an out-of-range cast.
  const double ratio = std::floor(sim.duration_s / sim.sample_period_s + 1e-9);
  if (!(ratio >= 0.0)) {
    return 1;
  }
  if (ratio >= static_cast<double>(kMaxSamples - 1)) {
    return kMaxSamples;
  }
  return static_cast<std::size_t>(ratio) + 1;
}

ScenarioRun run_scenario(const ScenarioConfig& scenario, MeasurementModel& measurement) {
  std::vector<control::ControllerConfig> configs;
  configs.reserve(scenario.sim.controllers.size());
  for (const control::ControllerKind kind : scenario.sim.controllers) {
    configs.push_back(controller_config(scenario, kind));
  }
  return run_scenario_with(scenario, configs, measurement);
}

ScenarioRun run_scenario_with(const ScenarioConfig& scenario,
                              const std::vector<control::ControllerConfig>& controllers,
                              MeasurementModel& measurement) {
  ScenarioRun run;
  const std::size_t n = sample_count(scenario.sim);
  run.time_s.reserve(n);
  run.reference.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t_s = static_cast<double>(k) * scenario.sim.sample_period_s;
    run.time_s.push_back(t_s);
    run.reference.push_back(control::sample_trajectory(scenario.trajectory, t_s));
  }
  for (const control::ControllerConfig& config : controllers) {
    run.runs.push_back(run_one(scenario, config, measurement, run));
  }
  return run;
}

namespace {

/// The force of one controller's run from t_s >= transient_s on: its total variation and sum of
/// squares per axis over the n finite samples, the span between the first and the last of them,
/// and whether any sample was not finite (which makes both figures n/a).
struct ControlEffort {
  Vec4 tv = Vec4::Zero();
  Vec4 sum_sq = Vec4::Zero();
  std::size_t n = 0;
  bool nonfinite = false;
  double window_s = kNaN;

  double tv_per_s(Eigen::Index i) const {
    return nonfinite || !(window_s > 0.0) ? kNaN : tv[i] / window_s;
  }
  double rms(Eigen::Index i) const { return nonfinite ? kNaN : ErrorWindow::rms(sum_sq[i], n); }
};

ControlEffort control_effort(const ScenarioRun& run, const ControllerRun& cr, double transient_s) {
  ControlEffort e;
  double t_first = kNaN;
  double t_last = kNaN;
  for (std::size_t k = 0; k < run.time_s.size(); ++k) {
    const double t_s = run.time_s[k];
    const StepRecord& r = cr.steps[k];
    if (t_s < transient_s) {
      continue;
    }
    if (!r.force.allFinite()) {
      e.nonfinite = true;
      continue;
    }
    if (e.n > 0) {
      e.tv += (r.force - cr.steps[k - 1].force).cwiseAbs();
    } else {
      t_first = t_s;
    }
    t_last = t_s;
    e.sum_sq += r.force.cwiseAbs2();
    ++e.n;
  }
  e.window_s = t_last - t_first;
  return e;
}

/// One controller's metrics: the errors after the transient and (for a disturbed scenario,
/// NaN otherwise) after the disturbance's start, and its control effort.
ControllerMetrics metrics_of(const ScenarioConfig& scenario, const ScenarioRun& run,
                             const ControllerRun& cr) {
  const bool disturbed = scenario.disturbance.enabled;
  ControllerMetrics m;
  m.kind = cr.kind;
  m.diverged = cr.diverged;
  m.diverged_at_s = cr.diverged_at_s;
  m.invalid_outputs = cr.invalid_outputs;
  Window after_transient;
  after_transient.start_s = scenario.sim.transient_s;
  Window after_disturbance;
  after_disturbance.start_s = scenario.disturbance.start_s;
  for (std::size_t k = 0; k < run.time_s.size(); ++k) {
    after_transient.add(run.time_s[k], cr.steps[k].error);
    if (disturbed) {
      after_disturbance.add(run.time_s[k], cr.steps[k].error);
    }
  }
  const ControlEffort effort = control_effort(run, cr, scenario.sim.transient_s);
  m.position_rms_after_transient_m = after_transient.pos_rms();
  m.position_max_after_transient_m = after_transient.pos_maximum();
  m.position_rms_after_disturbance_m = disturbed ? after_disturbance.pos_rms() : kNaN;
  m.position_max_after_disturbance_m = disturbed ? after_disturbance.pos_maximum() : kNaN;
  for (Eigen::Index i = 0; i < 4; ++i) {
    AxisMetrics& a = m.axes[static_cast<std::size_t>(i)];
    a.rms_error_after_transient = after_transient.axis_rms(i);
    a.max_error_after_transient = after_transient.axis_max(i);
    a.rms_error_after_disturbance = disturbed ? after_disturbance.axis_rms(i) : kNaN;
    a.max_error_after_disturbance = disturbed ? after_disturbance.axis_max(i) : kNaN;
    a.control_tv_per_s = effort.tv_per_s(i);
    a.control_rms = effort.rms(i);
  }
  return m;
}

}  // namespace

std::vector<ControllerMetrics> compute_metrics(const ScenarioConfig& scenario,
                                               const ScenarioRun& run) {
  std::vector<ControllerMetrics> all;
  all.reserve(run.runs.size());
  for (const ControllerRun& cr : run.runs) {
    all.push_back(metrics_of(scenario, run, cr));
  }
  return all;
}

}  // namespace auv::sim
