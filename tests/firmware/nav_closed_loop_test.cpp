// The acceptance bounds, through the whole firmware over the virtual bus with the
// default realistic sensor set (DVL 3 Hz, 60 ms latency, ping averaging, noise; AHRS 100 Hz with
// accelerations, biases and drift; depth 20 Hz; thruster lag 50 ms) and the shipped firmware
// config (navigation filter, lag model): tracking against the direct loop of the same controller,
// estimation error and consistency, and a 10 s DVL dropout. Bounds are pinned with margin over
// the figures docs/firmware.md reports.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "auv/firmware/core/config.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sim/vehicle_thrusters.hpp"
#include "auv/sitl/one_process_run.hpp"
#include "run_setup.hpp"

namespace {

using auv::sim::can_node::CanRunResult;

using auv::test::RunSetup;

RunSetup load(const std::string& scenario, const std::vector<std::string>& overrides = {}) {
  RunSetup s = auv::test::load_run_setup(scenario, overrides);
  s.fw.loop.period_ms = s.scenario.sim.sample_period_s * 1e3;
  s.fw.controller.dt_s = s.scenario.sim.sample_period_s;
  s.fw.sensors.period_s = s.scenario.sim.sample_period_s;
  return s;
}

double direct_rms(const RunSetup& s) {
  const auv::sim::DirectLoopResult d = auv::sim::run_direct_loop(s.scenario, s.fw.controller);
  EXPECT_TRUE(d.ok) << d.error;
  return d.metrics.position_rms_after_transient_m;
}

// GSTA+TDE on the paper's disturbed spiral at Ts = 50 ms, over four sensor-noise seeds: each
// within 5 cm and within 2x the direct loop, the filter's errors within 2 cm and 2 cm/s; NEES
// inside its 95 % bounds on >= 90 % of the steps on average (one 40 s run's share moves by a few
// per cent from seed to seed: 0.88-0.96 measured for seeds 1-4).
TEST(NavClosedLoop, SpiralTs50WithThreeHertzDvl) {
  double nees_share_sum = 0.0;
  constexpr int kSeeds = 4;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    RunSetup s = load("spiral_disturbed_ts50.toml");
    s.node.noise_seed = static_cast<std::uint64_t>(seed);
    const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.missed_steps, 0U);
    const double ideal = direct_rms(s);
    EXPECT_LT(r.position_rms_m, 0.05) << "seed " << seed;
    EXPECT_LT(r.position_rms_m, 2.0 * ideal) << "seed " << seed << ", ideal " << ideal;
    EXPECT_LT(r.estimation.position_rms_m, 0.02) << "seed " << seed;
    EXPECT_LT(r.estimation.velocity_rms_m_s, 0.02) << "seed " << seed;
    nees_share_sum += r.estimation.nees_in_bounds_share;
  }
  EXPECT_GE(nees_share_sum / kSeeds, 0.90);
}

// Every other GSTA law within 5 cm at Ts = 50 ms (a law cannot beat the estimate it is given).
TEST(NavClosedLoop, OtherGstaLawsWithinFiveCentimetres) {
  for (const auto kind :
       {auv::control::ControllerKind::kNominalGsta, auv::control::ControllerKind::kFullModelGsta}) {
    RunSetup s = load("spiral_disturbed_ts50.toml");
    s.fw.controller.kind = kind;
    const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_LT(r.position_rms_m, 0.05) << static_cast<int>(kind);
  }
}

// Bottom lock lost for 10 s in the middle of the spiral: the vehicle keeps tracking (no
// failsafe) on the accelerometer and the position fix, with a bounded cost.
TEST(NavClosedLoop, TenSecondDvlDropoutKeepsTracking) {
  RunSetup s = load("spiral_disturbed_ts50.toml");
  s.node.dvl_dropout_start_s = 15.0;
  s.node.dvl_dropout_end_s = 25.0;
  const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
  ASSERT_TRUE(r.ok) << r.error;
  for (const auto& step : r.steps) {
    EXPECT_NE(step.firmware_mode, 4U) << "failsafe at t = " << step.t_s;
  }
  EXPECT_LT(r.position_rms_m, 0.10);
}

// No position system (node position.rate_hz = 0): DVL, AHRS and depth alone arm; the filter
// dead-reckons from its start at x, y = 0, which is where the plant starts (the world origin,
// so the frames agree), and both laws track within 5 cm and 2x their direct loop with an
// estimate within 2 cm.
TEST(NavClosedLoop, ArmsAndTracksWithoutAPositionFix) {
  for (const auto kind :
       {auv::control::ControllerKind::kGstaTde, auv::control::ControllerKind::kNominalGsta}) {
    RunSetup s = load("spiral_disturbed_ts50.toml");
    s.node.position.rate_hz = 0.0;
    s.fw.controller.kind = kind;
    const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
    ASSERT_TRUE(r.ok) << r.error;
    std::size_t tracking = 0;
    for (const auto& step : r.steps) {
      tracking += step.firmware_mode == 3U ? 1U : 0U;
      EXPECT_NE(step.firmware_mode, 4U) << "failsafe at t = " << step.t_s;
    }
    EXPECT_GT(tracking, 700U);
    EXPECT_LT(r.position_rms_m, 0.05) << static_cast<int>(kind);
    EXPECT_LT(r.position_rms_m, 2.0 * direct_rms(s)) << static_cast<int>(kind);
    EXPECT_LT(r.estimation.position_rms_m, 0.02) << static_cast<int>(kind);
    EXPECT_NE(r.firmware_report.find("nav_start: without a fix"), std::string::npos);
  }
}

// A 30 s DVL dropout without any fix: the accelerometer alone cannot hold 5 cm, so the
// uncertainty policy (shipped: hold at 0.1 m 1-sigma) triggers, and the summary says so.
TEST(NavClosedLoop, LongDropoutWithoutAFixTriggersThePolicy) {
  RunSetup s = load("spiral_disturbed_ts50.toml");
  s.node.position.rate_hz = 0.0;
  s.node.dvl_dropout_start_s = 5.0;
  s.node.dvl_dropout_end_s = 35.0;
  const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_NE(r.firmware_report.find("uncertainty_policy: hold bound_m 0.100 triggers 1"),
            std::string::npos)
      << r.firmware_report;
  EXPECT_GT(r.estimation.position_nees_in_bounds_share, 0.8);
}

}  // namespace

namespace {

/// The largest "<key> <number>" value in `report` (0 when absent).
double largest_after(const std::string& report, const std::string& key) {
  double m = 0.0;
  for (std::size_t at = report.find(key); at != std::string::npos;
       at = report.find(key, at + key.size())) {
    m = std::max(m, std::strtod(report.c_str() + at + key.size(), nullptr));
  }
  return m;
}

}  // namespace

// The false-alarm requirement (docs/firmware.md, "Consistency: innovation tests across sensors"):
// clean runs at the envelope's corners (thruster lag 25 and 200 ms, DVL at 1, 3 and 5 Hz, DVL and
// fix 60 and 300 ms late, fix on and off, both laws) raise none of the consistency alarms, numeric
// resets or rate-limit refusals, and keep a margin to the alarms (docs/firmware.md, "Consistency":
// the whole envelope measured the same way).
TEST(NavClosedLoop, EnvelopeCornersRaiseNoConsistencyAlarm) {
  double drift_max = 0.0;
  double nis_max = 0.0;
  for (const double tau_s : {0.025, 0.2}) {
    for (const double dvl_hz : {1.0, 3.0, 5.0}) {
      for (const double latency_ms : {60.0, 300.0}) {
        for (const double fix_hz : {3.0, 0.0}) {
          for (const auto kind : {auv::control::ControllerKind::kGstaTde,
                                  auv::control::ControllerKind::kNominalGsta}) {
            RunSetup s = load("spiral_disturbed_ts50.toml");
            s.node.thruster_time_constant_s = tau_s;
            s.node.dvl.rate_hz = dvl_hz;
            s.node.dvl.latency_ms = latency_ms;
            s.node.position.latency_ms = latency_ms;
            s.node.position.rate_hz = fix_hz;
            s.fw.controller.kind = kind;
            const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
            ASSERT_TRUE(r.ok) << r.error;
            const std::string& rep = r.firmware_report;
            const std::string where =
                "tau " + std::to_string(tau_s) + " dvl " + std::to_string(dvl_hz) + " Hz latency " +
                std::to_string(latency_ms) + " fix " + std::to_string(fix_hz) + "\n" + rep;
            EXPECT_EQ(rep.find("inconsistent"), std::string::npos) << where;
            EXPECT_NE(rep.find("nav_numeric_resets: 0\n"), std::string::npos) << where;
            EXPECT_NE(rep.find("sensor_rejected_implausible: dvl 0 position 0 depth 0 ahrs 0 "
                               "ahrs_motion 0\n"),
                      std::string::npos)
                << where;
            EXPECT_NE(rep.find("firmware_mode: armed (failsafe causes: none)"), std::string::npos)
                << where;
            drift_max = std::max(drift_max, largest_after(rep, "drift_max "));
            nis_max = std::max(nis_max, largest_after(rep, "nis_max "));
          }
        }
      }
    }
  }
  std::printf("largest drift statistic %.1f (alarm 40), largest NIS %.1f\n", drift_max, nis_max);
  EXPECT_LT(drift_max, 20.0);  // a factor 2 below the alarm
}
