// Closed loop: every shipped scenario, run in lock-step with the real controllers, meets the
// tracking bounds justified in docs/results.md ("Tracking bounds the tests enforce"). The same
// bounds are listed in sim_host/plots/make_results.py (BOUNDS) for that page: change both.
#include <gtest/gtest.h>

#include <cmath>
#include <iterator>
#include <string>

#include "auv/sim/measurement.hpp"
#include "auv/sim/output.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace {

using auv::control::ControllerKind;
using auv::sim::ControllerMetrics;

const std::string kDir = AUV_SIM_SCENARIO_DIR;
constexpr const char* kTdeNote =
    "GSTA+TDE above its bound: with Table 2's Mbar (0.29-0.51 of M) and Delta <= 0.2 most of H "
    "is left to the GSTA; see docs/results.md, Commentary";

std::vector<ControllerMetrics> run_metrics(const std::string& name,
                                           const std::vector<std::string>& sets = {}) {
  const auv::sim::ScenarioLoad load =
      auv::sim::load_scenario_file(kDir + "/" + name + ".toml", sets);
  EXPECT_TRUE(load.config.has_value()) << load.error;
  if (!load.config) {
    return {};
  }
  auv::sim::IdealMeasurement meas;
  const auv::sim::ScenarioRun run = auv::sim::run_scenario(*load.config, meas);
  return auv::sim::compute_metrics(*load.config, run);
}

const ControllerMetrics& of(const std::vector<ControllerMetrics>& all, ControllerKind k) {
  for (const ControllerMetrics& m : all) {
    if (m.kind == k) {
      return m;
    }
  }
  ADD_FAILURE() << "controller missing from run";
  return all.front();
}

constexpr Eigen::Index kZ = auv::control::kDofZ;
constexpr Eigen::Index kYaw = auv::control::kDofYaw;

/// Every controller of a run stayed bounded and produced only valid outputs.
void expect_all_bounded(const std::vector<ControllerMetrics>& all) {
  for (const ControllerMetrics& m : all) {
    EXPECT_FALSE(m.diverged) << auv::control::to_string(m.kind) << " diverged at "
                             << m.diverged_at_s << " s";
    EXPECT_EQ(m.invalid_outputs, 0U) << auv::control::to_string(m.kind);
  }
}

// Undisturbed spiral at Ts = 50 ms: GSTA+TDE tracks within 5 cm RMS after 5 s (the issue's
// acceptance bound, 5 % of the 1 m radius); the full-model oracle within 1 cm.
TEST(ClosedLoop, UndisturbedSpiralTs50TracksWithinBounds) {
  const auto all = run_metrics("spiral_undisturbed_ts50");
  ASSERT_EQ(all.size(), std::size(auv::control::kAllControllerKinds));
  expect_all_bounded(all);
  EXPECT_LT(of(all, ControllerKind::kGstaTde).position_rms_after_transient_m, 0.05) << kTdeNote;
  EXPECT_LT(of(all, ControllerKind::kNominalGsta).position_rms_after_transient_m, 0.05);
  EXPECT_LT(of(all, ControllerKind::kFullModelGsta).position_rms_after_transient_m, 0.01);
}

// Disturbed spiral at Ts = 50 ms: the section 5.1 disturbances do not break the 5 cm bound
// after they start, for GSTA+TDE and nominal GSTA; the oracle stays within 1 cm.
TEST(ClosedLoop, DisturbedSpiralTs50TracksWithinBoundsAfterDisturbance) {
  const auto all = run_metrics("spiral_disturbed_ts50");
  ASSERT_EQ(all.size(), std::size(auv::control::kAllControllerKinds));
  expect_all_bounded(all);
  EXPECT_LT(of(all, ControllerKind::kGstaTde).position_rms_after_disturbance_m, 0.05) << kTdeNote;
  EXPECT_LT(of(all, ControllerKind::kNominalGsta).position_rms_after_disturbance_m, 0.05);
  EXPECT_LT(of(all, ControllerKind::kFullModelGsta).position_rms_after_disturbance_m, 0.01);
}

// Ts = 100 ms, h = 200/400/800 ms: no controller diverges; GSTA+TDE stays within 10 cm RMS
// after the disturbance starts (twice the Ts = 50 ms bound: one period is 0.2 m of spiral
// path at 2 m/s); the oracle within 2 cm.
TEST(ClosedLoop, DisturbedSpiralTs100StaysWithinBoundsForEveryDelay) {
  for (const char* name : {"spiral_disturbed_ts100_h200", "spiral_disturbed_ts100_h400",
                           "spiral_disturbed_ts100_h800"}) {
    SCOPED_TRACE(name);
    const auto all = run_metrics(name);
    ASSERT_EQ(all.size(), std::size(auv::control::kAllControllerKinds));
    expect_all_bounded(all);
    EXPECT_LT(of(all, ControllerKind::kGstaTde).position_rms_after_disturbance_m, 0.10) << kTdeNote;
    EXPECT_LT(of(all, ControllerKind::kFullModelGsta).position_rms_after_disturbance_m, 0.02);
  }
}

// Section 5.3: a shorter TDE delay estimates H better, so h = 200 ms tracks no worse than
// h = 800 ms.
TEST(ClosedLoop, ShorterTdeDelayTracksNoWorse) {
  const double h200 = of(run_metrics("spiral_disturbed_ts100_h200"), ControllerKind::kGstaTde)
                          .position_rms_after_disturbance_m;
  const double h800 = of(run_metrics("spiral_disturbed_ts100_h800"), ControllerKind::kGstaTde)
                          .position_rms_after_disturbance_m;
  EXPECT_LE(h200, h800);
}

// Depth profile with kinks plus sinusoidal yaw (section 5.4): GSTA+TDE holds depth within 2 cm
// RMS and yaw within 0.02 rad RMS (about 1 degree) after the transient, disturbances included.
TEST(ClosedLoop, DepthYawProfileTracksWithinBounds) {
  const auto all = run_metrics("depth_yaw_ts100_h400");
  ASSERT_EQ(all.size(), std::size(auv::control::kAllControllerKinds));
  expect_all_bounded(all);
  const ControllerMetrics& tde = of(all, ControllerKind::kGstaTde);
  EXPECT_LT(tde.axes[kZ].rms_error_after_transient, 0.02);
  EXPECT_LT(tde.axes[kYaw].rms_error_after_transient, 0.02);
  EXPECT_LT(tde.position_rms_after_transient_m, 0.02);
}

// The survey spiral for realistic thrusters (0.4 m/s, not in the paper): with ideal sampling
// every GSTA law tracks within 5 mm RMS after the transient (measured 0.55-0.67 mm), the PID
// baseline within 2 cm (measured 3.7 mm), disturbances included.
TEST(ClosedLoop, SurveySpiralTracksWithinBounds) {
  const auto all = run_metrics("survey_spiral_realistic_ts50");
  ASSERT_EQ(all.size(), std::size(auv::control::kAllControllerKinds));
  expect_all_bounded(all);
  for (const ControllerKind k :
       {ControllerKind::kGstaTde, ControllerKind::kNominalGsta, ControllerKind::kFullModelGsta,
        ControllerKind::kGstaKnownInertia}) {
    EXPECT_LT(of(all, k).position_rms_after_transient_m, 0.005) << auv::control::to_string(k);
  }
  EXPECT_LT(of(all, ControllerKind::kPid).position_rms_after_transient_m, 0.02);
}

// A run is reproducible in-process: two runs give the same numbers bit for bit.
TEST(ClosedLoop, RunsAreBitForBitRepeatable) {
  const auto a = run_metrics("spiral_disturbed_ts100_h400");
  const auto b = run_metrics("spiral_disturbed_ts100_h400");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].position_rms_after_transient_m, b[i].position_rms_after_transient_m);
    EXPECT_EQ(a[i].axes[0].control_tv_per_s, b[i].axes[0].control_tv_per_s);
  }
}

}  // namespace

namespace {

// +-30 % model error (every mass and drag coefficient of the vehicle 1.3 or 0.7 times the
// controllers' model): no law diverges, and the laws that estimate or ignore the hydrodynamics
// (GSTA+TDE, nominal GSTA, TDC) stay within 10 cm at Ts = 50 ms and 40 cm at 100 ms (measured
// worst: 0.067 m nominal at 50 ms, 0.28 m TDC at 100 ms, both on the heavier vehicle; the 5 / 10 cm
// bounds of the exact model do not hold under +30 %: docs/results.md).
TEST(ClosedLoop, ModelErrorCasesStayWithinBounds) {
  for (const auto& [name, bound] : {std::pair{"spiral_disturbed_ts50_mass130", 0.10},
                                    {"spiral_disturbed_ts50_mass070", 0.10},
                                    {"spiral_disturbed_ts100_h400_mass130", 0.40},
                                    {"spiral_disturbed_ts100_h400_mass070", 0.40}}) {
    SCOPED_TRACE(name);
    const auto all = run_metrics(name);
    ASSERT_EQ(all.size(), std::size(auv::control::kAllControllerKinds));
    expect_all_bounded(all);
    for (const ControllerKind k :
         {ControllerKind::kGstaTde, ControllerKind::kNominalGsta, ControllerKind::kTdc}) {
      EXPECT_LT(of(all, k).position_rms_after_disturbance_m, bound) << auv::control::to_string(k);
    }
  }
}

// Model error changes the plant only: the +30 % vehicle moves differently under the same law, so
// the law that knows no hydrodynamics (nominal GSTA) gets different numbers than on the exact
// plant, while it is configured identically.
TEST(ClosedLoop, ModelErrorChangesThePlant) {
  const double exact = of(run_metrics("spiral_disturbed_ts50"), ControllerKind::kNominalGsta)
                           .position_rms_after_disturbance_m;
  const double heavy =
      of(run_metrics("spiral_disturbed_ts50_mass130"), ControllerKind::kNominalGsta)
          .position_rms_after_disturbance_m;
  EXPECT_GT(std::abs(heavy - exact), 1e-4) << exact << " " << heavy;
}

}  // namespace
