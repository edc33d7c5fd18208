// The direct loop's metrics (auv/sim/runner.hpp compute_metrics) on hand-made runs, where every
// figure has a closed form: the control effort after the transient and the non-finite rule; and
// the number spellings of the results files (auv/sim/output.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "auv/sim/output.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace {

using auv::control::Vec4;
using auv::sim::ControllerMetrics;
using auv::sim::ScenarioConfig;
using auv::sim::ScenarioRun;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// One controller's run at t = 0, 1, ..., with the given surge force (other axes 0) and no error.
ScenarioRun run_with_surge(const std::vector<double>& surge_n) {
  ScenarioRun run;
  auv::sim::ControllerRun cr;
  for (std::size_t k = 0; k < surge_n.size(); ++k) {
    run.time_s.push_back(static_cast<double>(k));
    run.reference.emplace_back();
    auv::sim::StepRecord r;
    r.force = Vec4(surge_n[k], 0.0, 0.0, 0.0);
    cr.steps.push_back(r);
  }
  run.runs.push_back(cr);
  return run;
}

ScenarioConfig undisturbed(double transient_s) {
  ScenarioConfig c;
  c.sim.transient_s = transient_s;
  c.disturbance.enabled = false;
  return c;
}

// TV and RMS count the samples from the transient's end on: the forces before it (large here)
// change neither; TV is per second of the span between the first and last counted sample.
TEST(Metrics, ControlEffortCountsTheSamplesAfterTheTransientOnly) {
  const ScenarioRun run = run_with_surge({100.0, -50.0, 1.0, 3.0, 0.0});
  const std::vector<ControllerMetrics> m = auv::sim::compute_metrics(undisturbed(2.0), run);
  ASSERT_EQ(m.size(), 1U);
  EXPECT_DOUBLE_EQ(m[0].axes[0].control_tv_per_s, (2.0 + 3.0) / 2.0);
  EXPECT_DOUBLE_EQ(m[0].axes[0].control_rms, std::sqrt((1.0 + 9.0 + 0.0) / 3.0));
  EXPECT_DOUBLE_EQ(m[0].axes[1].control_tv_per_s, 0.0);
  EXPECT_DOUBLE_EQ(m[0].axes[1].control_rms, 0.0);
  // No disturbance: its window's figures are n/a.
  EXPECT_TRUE(std::isnan(m[0].position_rms_after_disturbance_m));
  EXPECT_TRUE(std::isnan(m[0].axes[0].rms_error_after_disturbance));
}

// One non-finite force after the transient makes both effort figures n/a (NaN) on every axis;
// the error figures are not affected. Before the transient it counts for nothing.
TEST(Metrics, ANonFiniteForceAfterTheTransientMakesTheEffortNotAvailable) {
  const std::vector<ControllerMetrics> after =
      auv::sim::compute_metrics(undisturbed(2.0), run_with_surge({0.0, 0.0, 1.0, kNaN, 2.0}));
  for (const auto& a : after[0].axes) {
    EXPECT_TRUE(std::isnan(a.control_tv_per_s));
    EXPECT_TRUE(std::isnan(a.control_rms));
  }
  EXPECT_DOUBLE_EQ(after[0].position_rms_after_transient_m, 0.0);
  const std::vector<ControllerMetrics> before =
      auv::sim::compute_metrics(undisturbed(2.0), run_with_surge({kNaN, 0.0, 1.0, 3.0, 2.0}));
  EXPECT_DOUBLE_EQ(before[0].axes[0].control_tv_per_s, (2.0 + 1.0) / 2.0);
}

// A single counted sample spans no time: TV is n/a, the RMS is that sample's magnitude.
TEST(Metrics, OneSampleAfterTheTransientHasNoTotalVariation) {
  const std::vector<ControllerMetrics> m =
      auv::sim::compute_metrics(undisturbed(2.0), run_with_surge({5.0, 5.0, -4.0}));
  EXPECT_TRUE(std::isnan(m[0].axes[0].control_tv_per_s));
  EXPECT_DOUBLE_EQ(m[0].axes[0].control_rms, 4.0);
}

// The results files' numbers: nine significant digits; a non-finite value is "nan" in CSV and
// null in JSON, whatever the platform's printf makes of it.
TEST(OutputNumbers, CsvAndJsonSpellNonFiniteValuesTheirOwnWay) {
  EXPECT_EQ(auv::sim::csv_num(1.5), "1.5");
  EXPECT_EQ(auv::sim::csv_num(0.1 + 0.2), "0.3");
  EXPECT_EQ(auv::sim::csv_num(-123456789.25), "-123456789");
  EXPECT_EQ(auv::sim::csv_num(kNaN), "nan");
  EXPECT_EQ(auv::sim::csv_num(-std::numeric_limits<double>::infinity()), "nan");
  EXPECT_EQ(auv::sim::json_num(1.5), "1.5");
  EXPECT_EQ(auv::sim::json_num(kNaN), "null");
  EXPECT_EQ(auv::sim::json_num(std::numeric_limits<double>::infinity()), "null");
}

}  // namespace
