// Reference feasibility: the exact-tracking force really makes the plant follow the reference,
// its allocation is the firmware's, and the shipped thruster sizings are what docs/simulator.md
// ("Feasibility") says.
#include "auv/sim/feasibility.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "alloc_counter.hpp"
#include "auv/control/kinematics.hpp"
#include "auv/control/reference.hpp"
#include "auv/sim/disturbance.hpp"
#include "auv/sim/plant.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sim/vehicle_thrusters.hpp"
#include "auv/vehicle/allocation.hpp"
#include "auv/vehicle/description.hpp"

namespace {

using auv::control::Vec4;
using auv::sim::analyse_feasibility;
using auv::sim::exact_tracking;
using auv::sim::FeasibilityReport;
using auv::sim::ScenarioConfig;

const std::string kScenarios = AUV_SIM_SCENARIO_DIR;
const std::string kFwDir = AUV_FW_CONFIG_DIR;

ScenarioConfig scenario(const std::string& name, const std::vector<std::string>& sets = {}) {
  const auv::sim::ScenarioLoad l =
      auv::sim::load_scenario_file(kScenarios + "/" + name + ".toml", sets);
  EXPECT_TRUE(l.config.has_value()) << l.error;
  return *l.config;
}

/// The vehicle description of a shipped auv-fw config (what the firmware allocates with).
auv::vehicle::VehicleDescription fw_config(const std::string& file) {
  auv::vehicle::VehicleDescription v;
  std::string err;
  EXPECT_TRUE(auv::vehicle::load_vehicle_description(kFwDir + "/" + file, v, err)) << err;
  return v;
}

// Feeding the exact-tracking force (evaluated at every RK4 stage time) into the plant's own
// derivative, started on the reference, reproduces the reference: F = M dxi2 - G(xi2) - rho is
// the force the plant needs, disturbance and the rotating frame (tangent heading) included.
TEST(Feasibility, ExactTrackingForceDrivesThePlantAlongTheReference) {
  ScenarioConfig sc = scenario("spiral_disturbed_ts50", {"trajectory.spiral.heading_mode=tangent",
                                                         "disturbance.start_s=1.0"});
  const double dt = 1e-3;
  const auto derivative = [&](const auv::sim::PlantState& s, double t) {
    const Vec4 f = exact_tracking(sc, t, t).force;
    return auv::sim::plant_derivative(sc.plant, s, f,
                                      auv::sim::disturbance_force(sc.disturbance, t));
  };
  auv::sim::PlantState s;
  const auv::control::ReferenceSample r0 = auv::control::sample_trajectory(sc.trajectory, 0.0);
  s.pose = r0.pos;
  s.body_vel = exact_tracking(sc, 0.0, 0.0).body_vel;
  double max_err = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * dt;
    const auto add = [](const auv::sim::PlantState& a, const auv::sim::PlantDerivative& d,
                        double h) {
      auv::sim::PlantState o;
      o.pose = a.pose + h * d.pose_rate;
      o.body_vel = a.body_vel + h * d.body_acc;
      return o;
    };
    const auto k1 = derivative(s, t);
    const auto k2 = derivative(add(s, k1, dt / 2.0), t + dt / 2.0);
    const auto k3 = derivative(add(s, k2, dt / 2.0), t + dt / 2.0);
    const auto k4 = derivative(add(s, k3, dt), t + dt);
    s.pose += dt / 6.0 * (k1.pose_rate + 2.0 * k2.pose_rate + 2.0 * k3.pose_rate + k4.pose_rate);
    s.body_vel += dt / 6.0 * (k1.body_acc + 2.0 * k2.body_acc + 2.0 * k3.body_acc + k4.body_acc);
    const auv::control::ReferenceSample r = auv::control::sample_trajectory(sc.trajectory, t + dt);
    Vec4 e = r.pos - s.pose;
    e(3) = auv::control::wrap_pi(e(3));
    max_err = std::max(max_err, e.cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_err, 1e-6);
  // Without the disturbance term the same force misses by the disturbance's effect.
  EXPECT_NE(exact_tracking(sc, 2.0, 2.0).force(2), exact_tracking(sc, 2.0, 0.5).force(2));
}

// A pure descent (spiral of radius 0): F_w = k_w c + k_ww c^2 - W, shared equally by the two
// heave thrusters; nothing on the others; peak = RMS = the constant share.
TEST(Feasibility, PureDescentLoadsTheHeaveThrustersEqually) {
  const ScenarioConfig sc =
      scenario("spiral_undisturbed_ts50",
               {"trajectory.spiral.radius_m=0.0", "trajectory.spiral.descent_m_s=0.5"});
  const auv::vehicle::VehicleDescription fw = fw_config("auv-fw.toml");
  const FeasibilityReport r = analyse_feasibility(sc, auv::sim::thruster_set(fw, "fw"), 0.0);
  ASSERT_TRUE(r.valid);
  const double f_w = 65.6 * 0.5 + 296.8 * 0.25 + 5.0;
  const double share = f_w / 2.0 / 400.0;
  EXPECT_NEAR(r.thrusters[0].peak_share, share, 1e-9);
  EXPECT_NEAR(r.thrusters[1].peak_share, share, 1e-9);
  EXPECT_NEAR(r.thrusters[0].rms_share, share, 1e-9);
  for (std::size_t i = 2; i < 8; ++i) {
    EXPECT_LT(r.thrusters[i].peak_share, 1e-12) << i;
  }
  EXPECT_NEAR(r.peak_share, share, 1e-9);
  EXPECT_EQ(r.peak_thruster, 0U);
  EXPECT_NEAR(r.peak_force_abs(2), f_w, 1e-9);
  EXPECT_EQ(r.samples, 40001U);  // 40 s at the 1 ms inner step
  EXPECT_FALSE(r.exceeds_capacity());
  EXPECT_TRUE(auv::sim::feasibility_warning(r).empty());
}

// The thruster set is the allocator's the firmware runs (vehicle::ThrustAllocator): the same
// pseudo-inverse, and P F equals the allocation wherever it does not saturate.
TEST(Feasibility, ThrusterSetIsTheFirmwareAllocation) {
  const auv::vehicle::VehicleDescription fw = fw_config("auv-fw.toml");
  const auv::sim::ThrusterSet set = auv::sim::thruster_set(fw, "fw");
  const auv::vehicle::ThrustAllocator alloc(fw.allocation);
  ASSERT_EQ(set.pseudo_inverse.rows(), 8);
  const Vec4 f(300.0, -450.0, 120.0, 80.0);
  const auv::vehicle::AllocationResult a = alloc.allocate(f);
  ASSERT_EQ(a.saturated_mask, 0);
  const Eigen::VectorXd t = set.pseudo_inverse * f;
  for (Eigen::Index i = 0; i < 8; ++i) {
    EXPECT_DOUBLE_EQ(t(i), a.thrust_n(i)) << i;
  }
  EXPECT_EQ(set.names[7], "lateral_aft_starboard");
  EXPECT_DOUBLE_EQ(set.max_thrust_n(0), 400.0);
  EXPECT_DOUBLE_EQ(set.max_thrust_n(2), 3000.0);
}

// The shipped sizings (docs/simulator.md, "Feasibility"): the paper's spiral is feasible with a
// third of the capacity to spare on the default thrusters and not at all on the realistic ones,
// where the survey spiral is.
TEST(Feasibility, ShippedThrusterSizings) {
  const auv::sim::ThrusterSet paper = auv::sim::thruster_set(fw_config("auv-fw.toml"), "fw");
  const auv::sim::ThrusterSet real =
      auv::sim::thruster_set(fw_config("auv-fw-realistic.toml"), "fw-realistic");
  const ScenarioConfig spiral = scenario("spiral_disturbed_ts50");
  const FeasibilityReport a = analyse_feasibility(spiral, paper, 0.0);
  ASSERT_TRUE(a.valid);
  // 3000 N surge/lateral: the 400 N heave thrusters are the busiest (46.5 %).
  EXPECT_GT(a.peak_share, 0.40);
  EXPECT_LT(a.peak_share, 0.50);
  EXPECT_TRUE(a.disturbance_included);
  EXPECT_DOUBLE_EQ(a.over_capacity_fraction, 0.0);
  EXPECT_TRUE(auv::sim::feasibility_warning(a).empty());

  const FeasibilityReport b = analyse_feasibility(spiral, real, 0.0);
  EXPECT_TRUE(b.exceeds_capacity());
  EXPECT_GT(b.peak_share, 9.0);
  const std::string w = auv::sim::feasibility_warning(b);
  EXPECT_EQ(w.rfind("WARNING: exact tracking of this reference needs ", 0), 0U) << w;
  EXPECT_NE(w.find(b.thrusters[b.peak_thruster].name), std::string::npos) << w;
  EXPECT_NE(auv::sim::feasibility_summary_lines(b).find("reference_feasible: no\n"),
            std::string::npos);

  const FeasibilityReport c =
      analyse_feasibility(scenario("survey_spiral_realistic_ts50"), real, 0.0);
  ASSERT_TRUE(c.valid);
  EXPECT_LT(c.peak_share, 0.5);
  EXPECT_GT(c.peak_share, 0.3);
}

// The window follows the trajectory's start (auv-sim can starts it on the topside's command):
// trajectory time 0 at t = start, the disturbance on its own clock; no start, no report.
TEST(Feasibility, WindowStartsWithTheTrajectory) {
  const ScenarioConfig sc = scenario("spiral_disturbed_ts50");
  // The realistic sizing: its peak is a lateral thruster's, which comes back every lap.
  const auv::sim::ThrusterSet set =
      auv::sim::thruster_set(fw_config("auv-fw-realistic.toml"), "fw-realistic");
  const FeasibilityReport r0 = analyse_feasibility(sc, set, 0.0);
  const FeasibilityReport r1 = analyse_feasibility(sc, set, 1.0);
  ASSERT_TRUE(r1.valid);
  EXPECT_EQ(r1.samples, 39001U);
  EXPECT_DOUBLE_EQ(r1.start_s, 1.0);
  // The spiral's peak comes back every lap; the same instant of the trajectory, 1 s later.
  EXPECT_NEAR(r1.peak_time_s, r0.peak_time_s + 1.0, 1e-9);
  EXPECT_FALSE(analyse_feasibility(sc, set, -1.0).valid);
  EXPECT_FALSE(analyse_feasibility(sc, set, 40.0).valid);
  EXPECT_EQ(auv::sim::feasibility_summary_lines(analyse_feasibility(sc, set, -1.0)),
            "reference_feasibility: n/a (no trajectory in this run)\n");
}

}  // namespace

namespace {

// The analysis allocates its per-thruster sums once, not per reference sample (it runs once per
// 1 ms over the whole run: an hour of bench plant is 3.6 million samples): twice the duration
// costs no more allocations.
TEST(Feasibility, AllocationsDoNotGrowWithTheRunLength) {
  const auv::sim::ThrusterSet set = auv::sim::thruster_set(fw_config("auv-fw.toml"), "fw");
  const ScenarioConfig short_run = scenario("spiral_disturbed_ts50", {"sim.duration_s=10.0"});
  const ScenarioConfig long_run = scenario("spiral_disturbed_ts50", {"sim.duration_s=40.0"});
  (void)analyse_feasibility(short_run, set, 0.0);  // warm-up (first-use allocations)
  const auv::test::AllocationScope a;
  const FeasibilityReport r_short = analyse_feasibility(short_run, set, 0.0);
  const std::uint64_t n_short = a.allocations();
  const auv::test::AllocationScope b;
  const FeasibilityReport r_long = analyse_feasibility(long_run, set, 0.0);
  const std::uint64_t n_long = b.allocations();
  ASSERT_TRUE(r_short.valid && r_long.valid);
  EXPECT_GT(r_long.samples, 3 * r_short.samples);
  EXPECT_EQ(n_long, n_short) << "short " << n_short << ", long " << n_long;
}

}  // namespace
