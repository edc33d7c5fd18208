// The three paper laws and the PID baseline through the TrackingController facade: closed-loop
// identities (signs), convergence on a 4-DOF plant, limits and anti-windup, non-finite inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "auv/control/gsta.hpp"
#include "auv/control/kinematics.hpp"
#include "auv/control/model.hpp"
#include "auv/control/reference.hpp"
#include "auv/control/tracking_controller.hpp"
#include "plant4dof.hpp"

namespace auv::control {
namespace {

using test::Plant4Dof;

constexpr ControllerKind kAllKinds[] = {ControllerKind::kFullModelGsta,
                                        ControllerKind::kNominalGsta, ControllerKind::kGstaTde,
                                        ControllerKind::kPid, ControllerKind::kGstaKnownInertia};

ControllerConfig config_for(ControllerKind kind, double dt_s = 0.05) {
  ControllerConfig cfg;
  cfg.kind = kind;
  cfg.dt_s = dt_s;
  cfg.tde_delay_s = 4.0 * dt_s;
  return cfg;
}

/// d sigma / dt at a state for a force, from the plant's exact derivative (no disturbance).
Vec4 sigma_dot(const Plant4Dof& plant, const ReferenceSample& ref, const StateEstimate& x,
               const Vec4& gamma, const Vec4& force, Vec4* d_body_vel = nullptr) {
  Vec4 d_pose;
  Vec4 dxi2;
  plant.derivative(x.pose, x.body_vel, force, Vec4::Zero(), d_pose, dxi2);
  if (d_body_vel != nullptr) {
    *d_body_vel = dxi2;
  }
  const double psi = x.pose(kDofYaw);
  const Vec4 de = ref.vel - rotation_j(psi) * x.body_vel;
  return ref.acc - rotation_j_dot(psi, x.body_vel(kDofYaw)) * x.body_vel - rotation_j(psi) * dxi2 +
         gamma.cwiseProduct(de);
}

/// theta = -K1 phi1(sigma) + lambda for the lambda the last update used.
Vec4 theta_of(const ControllerConfig& cfg, const Vec4& sigma, const Vec4& lambda) {
  const Gsta g(cfg.gsta, cfg.dt_s);
  return g.theta(sigma) - g.lambda() + lambda;
}

/// A random but finite (reference, state) pair.
struct RandomCase {
  ReferenceSample ref;
  StateEstimate x;
};
RandomCase random_case(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RandomCase c;
  for (Eigen::Index i = 0; i < 4; ++i) {
    c.ref.pos(i) = 2.0 * u(rng);
    c.ref.vel(i) = u(rng);
    c.ref.acc(i) = u(rng);
    c.x.pose(i) = 2.0 * u(rng);
    c.x.body_vel(i) = u(rng);
  }
  c.x.pose(kDofYaw) = std::numbers::pi * u(rng);
  return c;
}

// Eq 31 is exact: with the true M and G the closed loop is d sigma/dt = theta, so the GSTA sign
// (theta = -K1 phi1 + lambda) drives sigma to zero.
TEST(FullModel, ClosedLoopSigmaDotEqualsTheta) {
  const ControllerConfig cfg = config_for(ControllerKind::kFullModelGsta);
  TrackingController c(cfg);
  const Plant4Dof plant(cfg.model);
  std::mt19937 rng(7);
  for (int k = 0; k < 50; ++k) {
    const RandomCase rc = random_case(rng);
    const ControlOutput out = c.update(rc.ref, rc.x);
    ASSERT_TRUE(out.valid);
    const Vec4 expected = theta_of(cfg, out.sigma, c.gsta_lambda());
    const Vec4 actual = sigma_dot(plant, rc.ref, rc.x, cfg.gamma, out.force);
    EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + expected.norm())) << k;
  }
  EXPECT_NE(c.gsta_lambda(), Vec4::Zero());
}

// Eq 35 with Mhat = M ("GSTA, known inertia") leaves exactly the unmodelled G:
// d sigma/dt = theta - J M^-1 G(xi2).
TEST(NominalGsta, KnownInertiaClosedLoopLeavesOnlyTheUnmodelledG) {
  const ControllerConfig cfg = config_for(ControllerKind::kGstaKnownInertia);
  TrackingController c(cfg);
  const Plant4Dof plant(cfg.model);
  std::mt19937 rng(11);
  for (int k = 0; k < 50; ++k) {
    const RandomCase rc = random_case(rng);
    const ControlOutput out = c.update(rc.ref, rc.x);
    ASSERT_TRUE(out.valid);
    const Vec4 residual =
        -rotation_j(rc.x.pose(kDofYaw)) *
        hydrodynamics_g(cfg.model, rc.x.body_vel).cwiseQuotient(mass_diagonal(cfg.model));
    const Vec4 expected = theta_of(cfg, out.sigma, c.gsta_lambda()) + residual;
    const Vec4 actual = sigma_dot(plant, rc.ref, rc.x, cfg.gamma, out.force);
    EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + expected.norm())) << k;
  }
}

// The paper's nominal law knows no hydrodynamics: with mhat all zero it maps the acceleration
// through Mbar (Table 2), not through the model's M, and gives exactly the force of mhat = Mbar.
// "GSTA, known inertia" gives exactly the force of mhat = M. Both keep the eq 35 closed loop
// d sigma/dt = theta + J (Mhat^-1 (F) - M^-1 (F + G)) with their own Mhat.
TEST(NominalGsta, DefaultMassIsMbarAndKnownInertiaIsTheModelM) {
  const TrajectoryConfig traj;
  ControllerConfig fair = config_for(ControllerKind::kNominalGsta);
  ControllerConfig explicit_mbar = fair;
  explicit_mbar.mhat = fair.mbar;
  ControllerConfig known = config_for(ControllerKind::kGstaKnownInertia);
  ControllerConfig explicit_m = config_for(ControllerKind::kNominalGsta);
  explicit_m.mhat = mass_diagonal(explicit_m.model);
  EXPECT_EQ(nominal_mass(fair), fair.mbar);
  TrackingController a(fair);
  TrackingController b(explicit_mbar);
  TrackingController c(known);
  TrackingController d(explicit_m);
  Plant4Dof plant(fair.model);
  for (int k = 0; k < 100; ++k) {
    const ReferenceSample ref = sample_trajectory(traj, k * fair.dt_s);
    const StateEstimate x = plant.state();
    const ControlOutput oa = a.update(ref, x);
    const ControlOutput ob = b.update(ref, x);
    const ControlOutput oc = c.update(ref, x);
    const ControlOutput od = d.update(ref, x);
    ASSERT_TRUE(oa.valid && oc.valid);
    EXPECT_EQ(oa.force, ob.force) << k;
    EXPECT_EQ(oc.force, od.force) << k;
    if (k > 0) {
      EXPECT_GT((oa.force - oc.force).norm(), 1.0) << "the two variants must differ, k = " << k;
    }
    plant.step(oa.force, Vec4::Zero(), fair.dt_s);
  }
  EXPECT_EQ(c.kind(), ControllerKind::kGstaKnownInertia);
  EXPECT_EQ(to_string(ControllerKind::kGstaKnownInertia), "gsta_known_inertia");
}

// Eq 46 with +Delta Hhat gives eq 47: d sigma/dt = theta + J Mbar^-1 (H - Delta Hhat), with
// H = F - Mbar dxi2 (eq 37). With the misprinted -Delta Hhat of eq 45 this identity fails.
TEST(GstaTde, ClosedLoopMatchesEq47) {
  const ControllerConfig cfg = config_for(ControllerKind::kGstaTde);
  TrackingController c(cfg);
  Plant4Dof plant(cfg.model);
  const TrajectoryConfig traj;
  int checked = 0;
  for (int k = 0; k < 200; ++k) {
    const ReferenceSample ref = sample_trajectory(traj, k * cfg.dt_s);
    const StateEstimate x = plant.state();
    const ControlOutput out = c.update(ref, x);
    ASSERT_TRUE(out.valid);
    Vec4 dxi2;
    const Vec4 actual = sigma_dot(plant, ref, x, cfg.gamma, out.force, &dxi2);
    const Vec4 h = out.force - cfg.mbar.cwiseProduct(dxi2);
    const Vec4 expected =
        theta_of(cfg, out.sigma, c.gsta_lambda()) +
        rotation_j(x.pose(kDofYaw)) * (h - out.tde_estimate).cwiseQuotient(cfg.mbar);
    EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + expected.norm())) << k;
    if (out.tde_estimate.norm() > 1.0) {
      ++checked;
    }
    plant.step(out.force, Vec4::Zero(), cfg.dt_s);
  }
  EXPECT_GT(checked, 100);  // the TDE term was really in play
}

struct LoopStats {
  double rms_pos_error_m = 0.0;  ///< x, y, z over the tail window
  double rms_yaw_error_rad = 0.0;
  double max_force_n = 0.0;
  bool all_valid = true;
};

/// Closed loop on the RK4 plant: controller at dt_s, disturbance rho(t) integrated at dt_s/10.
template <class Disturbance>
LoopStats run_loop(const ControllerConfig& cfg, const TrajectoryConfig& traj, double t_end_s,
                   double tail_s, const Vec4& pose_offset, Disturbance rho) {
  TrackingController c(cfg);
  Plant4Dof plant(cfg.model);
  plant.set_state(sample_trajectory(traj, 0.0).pos + pose_offset, Vec4::Zero());
  LoopStats s;
  double sum_pos = 0.0;
  double sum_yaw = 0.0;
  int n = 0;
  const int steps = static_cast<int>(std::lround(t_end_s / cfg.dt_s));
  constexpr int kSub = 10;
  for (int k = 0; k < steps; ++k) {
    const double t = k * cfg.dt_s;
    const ControlOutput out = c.update(sample_trajectory(traj, t), plant.state());
    s.all_valid = s.all_valid && out.valid;
    s.max_force_n = std::max(s.max_force_n, out.force.head<3>().cwiseAbs().maxCoeff());
    if (t >= t_end_s - tail_s) {
      sum_pos += out.error.head<3>().squaredNorm();
      sum_yaw += out.error(kDofYaw) * out.error(kDofYaw);
      ++n;
    }
    for (int j = 0; j < kSub; ++j) {
      plant.step(out.force, rho(t + j * cfg.dt_s / kSub), cfg.dt_s / kSub, 1);
    }
  }
  s.rms_pos_error_m = std::sqrt(sum_pos / n);
  s.rms_yaw_error_rad = std::sqrt(sum_yaw / n);
  return s;
}

Vec4 no_disturbance(double) {
  return Vec4::Zero();
}

/// Section 5's disturbances, from t = 15 s: rho = [-3, 2 cos(2 pi f t), -5, 3 sin(2 pi f t)].
Vec4 paper_disturbance(double t) {
  if (t < 15.0) {
    return Vec4::Zero();
  }
  const double w = 2.0 * std::numbers::pi * 10.0;
  return (Vec4() << -3.0, 2.0 * std::cos(w * t), -5.0, 3.0 * std::sin(w * t)).finished();
}

const Vec4 kOffset = (Vec4() << 0.4, -0.3, 0.5, 0.3).finished();

/// A survey-speed helix (0.5 m/s horizontal, 0.2 m/s descent) for plain convergence checks.
TrajectoryConfig slow_spiral() {
  TrajectoryConfig traj;
  traj.spiral.omega_rad_s = 0.5;
  traj.spiral.descent_m_s = 0.2;
  return traj;
}

// Every law pulls the vehicle from an offset onto a survey-speed helix (Ts = 50 ms).
TEST(Controllers, EachKindConvergesOntoASurveySpeedSpiral) {
  for (const ControllerKind kind : kAllKinds) {
    const LoopStats s =
        run_loop(config_for(kind), slow_spiral(), 40.0, 10.0, kOffset, no_disturbance);
    EXPECT_TRUE(s.all_valid) << to_string(kind);
    // Requirements: sliding-mode laws within 1 cm / 0.01 rad; PID (no model) within 5 cm / 0.05.
    const bool pid = kind == ControllerKind::kPid;
    EXPECT_LT(s.rms_pos_error_m, pid ? 0.05 : 0.01) << to_string(kind);
    EXPECT_LT(s.rms_yaw_error_rad, pid ? 0.05 : 0.01) << to_string(kind);
  }
}

// The optional acceleration feedforward (m_ff = M) makes the PID follow the paper's fast spiral
// at least twice as closely as the pure PID (the rest is unmodelled drag).
TEST(Pid, AccelerationFeedforwardImprovesFastTracking) {
  const TrajectoryConfig traj;
  const ControllerConfig pure = config_for(ControllerKind::kPid);
  ControllerConfig ff = pure;
  ff.pid.feedforward_mass_kg = mass_diagonal(ff.model);
  const LoopStats s_pure = run_loop(pure, traj, 30.0, 10.0, Vec4::Zero(), no_disturbance);
  const LoopStats s_ff = run_loop(ff, traj, 30.0, 10.0, Vec4::Zero(), no_disturbance);
  EXPECT_TRUE(s_ff.all_valid);
  EXPECT_LT(s_ff.rms_pos_error_m, 0.5 * s_pure.rms_pos_error_m);
}

// The oracle started on the reference stays on it: only the sampling (ZOH) error remains,
// and it shrinks with the period.
TEST(FullModel, UndisturbedErrorIsOnlyTheSamplingError) {
  const TrajectoryConfig traj;
  double previous = std::numeric_limits<double>::infinity();
  for (const double ts : {0.05, 0.02, 0.01}) {
    const LoopStats s = run_loop(config_for(ControllerKind::kFullModelGsta, ts), traj, 10.0, 5.0,
                                 Vec4::Zero(), no_disturbance);
    EXPECT_LT(s.rms_pos_error_m, 0.01) << ts;
    EXPECT_LT(s.rms_pos_error_m, previous) << ts;
    previous = s.rms_pos_error_m;
  }
}

// The laws that know M track the paper's spiral with its disturbances at 50 and 100 ms.
TEST(Controllers, LawsWithTheTrueMassRejectThePaperDisturbances) {
  const TrajectoryConfig traj;
  for (const ControllerKind kind :
       {ControllerKind::kFullModelGsta, ControllerKind::kGstaKnownInertia}) {
    for (const double ts : {0.05, 0.1}) {
      const LoopStats s =
          run_loop(config_for(kind, ts), traj, 40.0, 20.0, Vec4::Zero(), paper_disturbance);
      EXPECT_TRUE(s.all_valid);
      EXPECT_LT(s.rms_pos_error_m, 0.02) << to_string(kind) << " Ts=" << ts;
      EXPECT_LT(s.rms_yaw_error_rad, 0.08) << to_string(kind) << " Ts=" << ts;
    }
  }
}

// With Mbar = M, Delta = 1 and h = Ts the TDE cancels H up to one period of delay, so the
// GSTA+TDE law comes close to the oracle on the paper's spiral with disturbances.
TEST(GstaTde, NearExactEstimateApproachesTheOracle) {
  const TrajectoryConfig traj;
  ControllerConfig cfg = config_for(ControllerKind::kGstaTde, 0.05);
  cfg.mbar = mass_diagonal(cfg.model);
  cfg.delta = Vec4::Ones();
  cfg.tde_delay_s = cfg.dt_s;
  const LoopStats s = run_loop(cfg, traj, 40.0, 20.0, Vec4::Zero(), paper_disturbance);
  EXPECT_TRUE(s.all_valid);
  EXPECT_LT(s.rms_pos_error_m, 0.01);
  EXPECT_LT(s.rms_yaw_error_rad, 0.03);
}

// With the paper's Table 2 gains (Mbar well below M, Delta <= 0.2) the loop stays bounded on
// the paper's spiral at 50 and 100 ms with h = 200 and 400 ms (accuracy: see docs/control.md).
TEST(GstaTde, TableTwoGainsStayBoundedOnThePaperSpiral) {
  const TrajectoryConfig traj;
  for (const double ts : {0.05, 0.1}) {
    ControllerConfig cfg = config_for(ControllerKind::kGstaTde, ts);
    cfg.tde_delay_s = 4.0 * ts;
    const LoopStats s = run_loop(cfg, traj, 40.0, 20.0, Vec4::Zero(), paper_disturbance);
    EXPECT_TRUE(s.all_valid);
    EXPECT_LT(s.rms_pos_error_m, 0.5) << ts;
    EXPECT_LT(s.rms_yaw_error_rad, 0.5) << ts;
    EXPECT_LT(s.max_force_n, 2e4) << ts;
  }
}

// The requirement on the shipped defaults (Table 2 gains, chosen mu1, mu2): GSTA+TDE
// tracks the undisturbed paper spiral at Ts = 50 ms (h = 200 ms) within 5 cm RMS after 5 s, and
// the disturbed one at Ts = 100 ms (h = 400 ms) within 10 cm RMS after the onset at 15 s.
TEST(GstaTde, DefaultGainsMeetThePaperSpiralRequirement) {
  const TrajectoryConfig traj;
  ControllerConfig fast = config_for(ControllerKind::kGstaTde, 0.05);
  fast.tde_delay_s = 0.2;
  const LoopStats s_fast = run_loop(fast, traj, 40.0, 35.0, Vec4::Zero(), no_disturbance);
  EXPECT_TRUE(s_fast.all_valid);
  EXPECT_LT(s_fast.rms_pos_error_m, 0.05);
  ControllerConfig slow = config_for(ControllerKind::kGstaTde, 0.1);
  slow.tde_delay_s = 0.4;
  const LoopStats s_slow = run_loop(slow, traj, 40.0, 25.0, Vec4::Zero(), paper_disturbance);
  EXPECT_TRUE(s_slow.all_valid);
  EXPECT_LT(s_slow.rms_pos_error_m, 0.10);
}

// The depth profile with a kink and the sinusoidal yaw of section 5.4 (Ts = 100 ms, h = 400 ms).
TEST(Controllers, GstaTdeTracksTheDepthYawProfile) {
  TrajectoryConfig traj;
  traj.kind = TrajectoryKind::kDepthYaw;
  ControllerConfig cfg = config_for(ControllerKind::kGstaTde, 0.1);
  cfg.tde_delay_s = 0.4;
  const LoopStats s = run_loop(cfg, traj, 60.0, 50.0, Vec4::Zero(), paper_disturbance);
  EXPECT_TRUE(s.all_valid);
  EXPECT_LT(s.rms_pos_error_m, 0.05);
  EXPECT_LT(s.rms_yaw_error_rad, 0.05);
}

}  // namespace
}  // namespace auv::control
namespace auv::control {
namespace {

/// A heave step (hold x, y, yaw; z_d = 3 m from rest at 0) that saturates the heave axis.
ReferenceSample heave_step() {
  ReferenceSample ref;
  ref.pos(kDofZ) = 3.0;
  return ref;
}

/// Runs the heave step; `report` decides whether and what to report as applied. Checks after
/// each step that the GSTA lambda / PID integral of heave did not move deeper into saturation.
struct WindupRun {
  int saturated_steps = 0;
  int frozen_violations = 0;
  double final_z_error_m = 0.0;
  double max_overshoot_m = 0.0;
};

template <class Report>
WindupRun run_heave_step(const ControllerConfig& cfg, double heave_limit_n, Report report) {
  TrackingController c(cfg);
  Plant4Dof plant(cfg.model);
  WindupRun r;
  const ReferenceSample ref = heave_step();
  Vec4 prev_state = Vec4::Zero();
  bool prev_short_positive = false;
  for (int k = 0; k < 1200; ++k) {
    const ControlOutput out = c.update(ref, plant.state());
    EXPECT_TRUE(out.valid);
    const Vec4 state = cfg.kind == ControllerKind::kPid ? c.pid_integral() : c.gsta_lambda();
    // After a step whose heave fell short upwards, the committed heave integrator must not
    // have moved in the direction that asks for more upward (positive) heave force.
    if (prev_short_positive) {
      const double moved = state(kDofZ) - prev_state(kDofZ);
      const double force_direction = cfg.kind == ControllerKind::kPid ? moved : -moved;
      if (force_direction > 1e-12) {
        ++r.frozen_violations;
      }
    }
    const Vec4 applied = report(c, out, heave_limit_n);
    const bool own_limit_up = (out.saturated_mask & (1U << kDofZ)) != 0U && out.force(kDofZ) > 0.0;
    prev_short_positive = own_limit_up || applied(kDofZ) < out.force(kDofZ) - 1.0;
    if (prev_short_positive) {
      ++r.saturated_steps;
    }
    prev_state = state;
    plant.step(applied, Vec4::Zero(), cfg.dt_s);
    r.max_overshoot_m = std::max(r.max_overshoot_m, plant.state().pose(kDofZ) - 3.0);
  }
  r.final_z_error_m = std::abs(plant.state().pose(kDofZ) - 3.0);
  return r;
}

// With the controller's own force limit, the output respects it, the mask reports it, the
// integrators freeze while saturated and the step settles without a wind-up overshoot.
TEST(AntiWindup, OwnLimitFreezesIntegratorsWhileSaturated) {
  for (const ControllerKind kind : kAllKinds) {
    ControllerConfig cfg = config_for(kind);
    const double limit = 80.0;
    cfg.force_limit = (Vec4() << 500.0, 500.0, limit, 200.0).finished();
    const WindupRun r =
        run_heave_step(cfg, limit, [](TrackingController&, const ControlOutput& out, double lim) {
          EXPECT_LE(std::abs(out.force(kDofZ)), lim);
          return out.force;
        });
    EXPECT_GT(r.saturated_steps, 20) << to_string(kind);
    EXPECT_EQ(r.frozen_violations, 0) << to_string(kind);
    EXPECT_LT(r.final_z_error_m, 0.02) << to_string(kind);
    EXPECT_LT(r.max_overshoot_m, 0.3) << to_string(kind);
  }
}

// Without an own limit, a saturation reported by the thrust allocation through
// report_applied() freezes the integrators the same way.
TEST(AntiWindup, ReportedSaturationFreezesIntegrators) {
  for (const ControllerKind kind : kAllKinds) {
    const ControllerConfig cfg = config_for(kind);
    const WindupRun r =
        run_heave_step(cfg, 80.0, [](TrackingController& c, const ControlOutput& out, double lim) {
          Vec4 applied = out.force;
          applied(kDofZ) = std::clamp(applied(kDofZ), -lim, lim);
          c.report_applied(applied);
          return applied;
        });
    EXPECT_GT(r.saturated_steps, 20) << to_string(kind);
    EXPECT_EQ(r.frozen_violations, 0) << to_string(kind);
    EXPECT_LT(r.final_z_error_m, 0.02) << to_string(kind);
  }
}

// A limit that is never reached changes nothing: the law is the paper's.
TEST(AntiWindup, UnreachedLimitLeavesTheLawUnchanged) {
  for (const ControllerKind kind : kAllKinds) {
    ControllerConfig limited = config_for(kind);
    limited.force_limit = Vec4::Constant(1e7);
    TrackingController a(config_for(kind));
    TrackingController b(limited);
    Plant4Dof plant(limited.model);
    const TrajectoryConfig traj = slow_spiral();
    for (int k = 0; k < 200; ++k) {
      const ReferenceSample ref = sample_trajectory(traj, k * 0.05);
      const ControlOutput oa = a.update(ref, plant.state());
      const ControlOutput ob = b.update(ref, plant.state());
      ASSERT_EQ(oa.force, ob.force) << to_string(kind) << " k=" << k;
      EXPECT_EQ(ob.saturated_mask, 0U);
      plant.step(oa.force, Vec4::Zero(), 0.05);
    }
  }
}

/// Sets one input component to NaN.
StateEstimate with_nan_pose(StateEstimate x) {
  x.pose(kDofX) = std::numeric_limits<double>::quiet_NaN();
  return x;
}

// A non-finite input gives valid == false and zero force, is counted, leaves the integrators
// untouched, and the following steps are those of a twin that never saw it.
TEST(Controllers, NonFiniteInputIsRefusedAndLeavesNoTrace) {
  for (const ControllerKind kind : kAllKinds) {
    const ControllerConfig cfg = config_for(kind);
    TrackingController a(cfg);
    TrackingController twin(cfg);
    Plant4Dof plant(cfg.model);
    const TrajectoryConfig traj = slow_spiral();
    for (int k = 0; k < 60; ++k) {
      const ReferenceSample ref = sample_trajectory(traj, k * cfg.dt_s);
      if (k == 30) {
        const Vec4 lambda = a.gsta_lambda();
        const Vec4 integral = a.pid_integral();
        const ControlOutput bad = a.update(ref, with_nan_pose(plant.state()));
        EXPECT_FALSE(bad.valid) << to_string(kind);
        EXPECT_EQ(bad.force, Vec4::Zero());
        EXPECT_TRUE(bad.error.allFinite() && bad.sigma.allFinite());
        EXPECT_EQ(a.gsta_lambda(), lambda);
        EXPECT_EQ(a.pid_integral(), integral);
        a.report_applied(bad.force);  // what a firmware would report: ignored, not an error
        ReferenceSample bad_ref = ref;
        bad_ref.acc(kDofYaw) = std::numeric_limits<double>::infinity();
        EXPECT_FALSE(a.update(bad_ref, plant.state()).valid);
        EXPECT_EQ(a.stats().nonfinite_input, 2U);
        EXPECT_EQ(a.stats().rejected_applied, 0U);
      }
      const ControlOutput oa = a.update(ref, plant.state());
      const ControlOutput ot = twin.update(ref, plant.state());
      ASSERT_TRUE(oa.valid);
      if (kind != ControllerKind::kGstaTde) {
        ASSERT_EQ(oa.force, ot.force) << to_string(kind) << " k=" << k;
      }
      plant.step(ot.force, Vec4::Zero(), cfg.dt_s);
    }
  }
}

// A non-finite applied force, or one reported before any step, is refused and counted.
TEST(Controllers, NonFiniteAppliedForceIsRefused) {
  for (const ControllerKind kind : kAllKinds) {
    TrackingController c(config_for(kind));
    c.report_applied(Vec4::Zero());
    EXPECT_EQ(c.stats().rejected_applied, 1U) << to_string(kind);
    const ControlOutput out = c.update(sample_trajectory(TrajectoryConfig{}, 0.0), {});
    ASSERT_TRUE(out.valid);
    Vec4 bad = out.force;
    bad(kDofYaw) = std::numeric_limits<double>::quiet_NaN();
    c.report_applied(bad);
    EXPECT_EQ(c.stats().rejected_applied, 2U);
    const ControlOutput next = c.update(sample_trajectory(TrajectoryConfig{}, 0.05), {});
    EXPECT_TRUE(next.valid);
    EXPECT_TRUE(next.force.allFinite());
  }
}

// A law whose output overflows (absurd but finite input) reports valid == false, zero force.
TEST(Controllers, NonFiniteOutputIsRefusedAndCounted) {
  for (const ControllerKind kind : kAllKinds) {
    TrackingController c(config_for(kind));
    ReferenceSample ref;
    ref.pos(kDofX) = 1e306;
    ref.vel(kDofX) = 1e306;
    ref.acc(kDofX) = 1e306;
    const ControlOutput out = c.update(ref, StateEstimate{});
    EXPECT_FALSE(out.valid) << to_string(kind);
    EXPECT_EQ(out.force, Vec4::Zero());
    EXPECT_EQ(c.stats().nonfinite_output, 1U);
    EXPECT_TRUE(c.gsta_lambda().allFinite());
    EXPECT_TRUE(c.pid_integral().allFinite());
  }
}

// reset() returns a controller to its freshly constructed behaviour (integrators, history).
TEST(Controllers, ResetRestoresFreshBehaviour) {
  for (const ControllerKind kind : kAllKinds) {
    const ControllerConfig cfg = config_for(kind);
    TrackingController used(cfg);
    const TrajectoryConfig traj = slow_spiral();
    Plant4Dof plant(cfg.model);
    for (int k = 0; k < 100; ++k) {
      const ControlOutput out = used.update(sample_trajectory(traj, k * cfg.dt_s), plant.state());
      plant.step(out.force, Vec4::Zero(), cfg.dt_s);
    }
    used.reset();
    TrackingController fresh(cfg);
    for (int k = 0; k < 20; ++k) {
      const ReferenceSample ref = sample_trajectory(traj, k * cfg.dt_s);
      const ControlOutput a = used.update(ref, plant.state());
      const ControlOutput b = fresh.update(ref, plant.state());
      ASSERT_EQ(a.force, b.force) << to_string(kind) << " k=" << k;
      plant.step(a.force, Vec4::Zero(), cfg.dt_s);
    }
  }
}

// A controller built from a refused config is inert: zero force, valid == false, counted.
TEST(Controllers, InvalidConfigGivesAnInertController) {
  ControllerConfig cfg;
  cfg.dt_s = -1.0;
  TrackingController c(cfg);
  EXPECT_EQ(c.config_error(), ConfigError::kBadPeriod);
  const ControlOutput out = c.update(ReferenceSample{}, StateEstimate{});
  EXPECT_FALSE(out.valid);
  EXPECT_EQ(out.force, Vec4::Zero());
  EXPECT_EQ(c.stats().invalid_config_steps, 1U);
  c.report_applied(Vec4::Ones());
  c.reset();
}

// The facade reports the kind and config it was built with; names round-trip.
TEST(Controllers, KindAndNamesRoundTrip) {
  for (const ControllerKind kind : kAllKinds) {
    const TrackingController c(config_for(kind, 0.1));
    EXPECT_EQ(c.kind(), kind);
    EXPECT_EQ(c.config().dt_s, 0.1);
    ControllerKind parsed = ControllerKind::kPid;
    ASSERT_TRUE(parse_controller_kind(to_string(kind), parsed));
    EXPECT_EQ(parsed, kind);
  }
  ControllerKind untouched = ControllerKind::kNominalGsta;
  EXPECT_FALSE(parse_controller_kind("GSTA_TDE", untouched));
  EXPECT_FALSE(parse_controller_kind("", untouched));
  EXPECT_EQ(untouched, ControllerKind::kNominalGsta);
  EXPECT_EQ(to_string(ControllerKind::kFullModelGsta), "full_model");
  EXPECT_EQ(to_string(ControllerKind::kNominalGsta), "nominal_gsta");
  EXPECT_EQ(to_string(ControllerKind::kGstaTde), "gsta_tde");
  EXPECT_EQ(to_string(ControllerKind::kPid), "pid");
  EXPECT_EQ(to_string(ControllerKind::kGstaKnownInertia), "gsta_known_inertia");
  EXPECT_EQ(to_string(ControllerKind::kTdc), "tdc");
}

// The TDE history takes the reported applied force: reporting the own output changes nothing,
// reporting a different force changes the estimate once it is d + 1 periods old.
TEST(GstaTde, HistoryUsesTheReportedAppliedForce) {
  const ControllerConfig cfg = config_for(ControllerKind::kGstaTde);
  const int d = tde_delay_periods(cfg);
  TrackingController silent(cfg);
  TrackingController echo(cfg);
  TrackingController other(cfg);
  const ReferenceSample ref = sample_trajectory(slow_spiral(), 0.0);
  const StateEstimate x{};
  for (int k = 0; k < d + 3; ++k) {
    const ControlOutput a = silent.update(ref, x);
    const ControlOutput b = echo.update(ref, x);
    const ControlOutput c = other.update(ref, x);
    ASSERT_EQ(a.force, b.force);
    ASSERT_EQ(a.tde_estimate, b.tde_estimate);
    if (k < d + 1) {  // F_{k-d-1} of eq 44 (the force held d + 1 periods ago) not yet F_0
      EXPECT_EQ(c.tde_estimate, a.tde_estimate) << k;
    } else {
      EXPECT_NE(c.tde_estimate, a.tde_estimate) << k;
    }
    echo.report_applied(b.force);
    other.report_applied(k == 0 ? Vec4(c.force * 0.5) : c.force);
  }
}

}  // namespace
}  // namespace auv::control

namespace auv::control {
namespace {

// TDC (Kim et al. 2016): with F = Mbar J^-1 (acc + Kd de + Kp e - dJ xi2) + Hhat and H = F - Mbar
// dxi2 (eq 37), the error obeys d(de)/dt = -Kd de - Kp e + J Mbar^-1 (H - Hhat) exactly. A sign
// or frame error in the law (e.g. Hhat subtracted, or J instead of J^-1) breaks this identity.
TEST(Tdc, ClosedLoopIsThePdErrorLawPlusTheEstimationError) {
  const ControllerConfig cfg = config_for(ControllerKind::kTdc);
  TrackingController c(cfg);
  Plant4Dof plant(cfg.model);
  const TrajectoryConfig traj;
  int checked = 0;
  for (int k = 0; k < 200; ++k) {
    const ReferenceSample ref = sample_trajectory(traj, k * cfg.dt_s);
    const StateEstimate x = plant.state();
    const ControlOutput out = c.update(ref, x);
    ASSERT_TRUE(out.valid);
    Vec4 dxi2;
    const Vec4 actual = sigma_dot(plant, ref, x, Vec4::Zero(), out.force, &dxi2);  // d(de)/dt
    const Vec4 h = out.force - cfg.mbar.cwiseProduct(dxi2);
    const Vec4 de = ref.vel - rotation_j(x.pose(kDofYaw)) * x.body_vel;
    Vec4 e = ref.pos - x.pose;
    e(kDofYaw) = wrap_pi(e(kDofYaw));
    const Vec4 expected =
        -cfg.tdc.kd.cwiseProduct(de) - cfg.tdc.kp.cwiseProduct(e) +
        rotation_j(x.pose(kDofYaw)) * (h - out.tde_estimate).cwiseQuotient(cfg.mbar);
    EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + expected.norm())) << k;
    if (out.tde_estimate.norm() > 1.0) {
      ++checked;
    }
    plant.step(out.force, Vec4::Zero(), cfg.dt_s);
  }
  EXPECT_GT(checked, 100);  // the estimate was really in play
  EXPECT_EQ(c.gsta_lambda(), Vec4::Zero());
}

// With Mbar = M and h = Ts the estimate lags H by one period: TDC tracks the paper's spiral with
// its disturbances within 1 cm at Ts = 50 ms (default gains, w = 15 rad/s).
TEST(Tdc, NearExactEstimateTracksThePaperSpiral) {
  ControllerConfig cfg = config_for(ControllerKind::kTdc, 0.05);
  cfg.mbar = mass_diagonal(cfg.model);
  cfg.tde_delay_s = cfg.dt_s;
  const LoopStats s =
      run_loop(cfg, TrajectoryConfig{}, 40.0, 20.0, Vec4::Zero(), paper_disturbance);
  EXPECT_TRUE(s.all_valid);
  EXPECT_LT(s.rms_pos_error_m, 0.01);
  EXPECT_LT(s.rms_yaw_error_rad, 0.05);
}

// With the Table 2 Mbar (0.29-0.51 of M; TDC's stability condition 0 < Mbar < 2 M holds) and the
// paper's delays the loop stays bounded on the paper's spiral at 50 and 100 ms, with the pole
// rule w = 0.75 / Ts of the shipped scenarios.
TEST(Tdc, TableTwoMbarStaysBoundedOnThePaperSpiral) {
  for (const double ts : {0.05, 0.1}) {
    for (const double h : {0.2, 0.4}) {
      ControllerConfig cfg = config_for(ControllerKind::kTdc, ts);
      cfg.tde_delay_s = h;
      const double w = 0.75 / ts;
      cfg.tdc.kp = Vec4::Constant(w * w);
      cfg.tdc.kd = Vec4::Constant(2.0 * w);
      const LoopStats s =
          run_loop(cfg, TrajectoryConfig{}, 40.0, 20.0, Vec4::Zero(), paper_disturbance);
      EXPECT_TRUE(s.all_valid) << ts << " " << h;
      EXPECT_LT(s.rms_pos_error_m, 0.3) << ts << " " << h;
    }
  }
}

// The applied force reported after saturation is the force the TDC history pairs with that
// period: a limit changes the later estimates, reporting the own output changes nothing.
TEST(Tdc, HistoryUsesTheReportedAppliedForce) {
  ControllerConfig cfg = config_for(ControllerKind::kTdc);
  TrackingController own(cfg);
  TrackingController plain(cfg);
  TrackingController halved(cfg);
  Plant4Dof plant(cfg.model);
  const TrajectoryConfig traj;
  bool differed = false;
  for (int k = 0; k < 40; ++k) {
    const ReferenceSample ref = sample_trajectory(traj, k * cfg.dt_s);
    const StateEstimate x = plant.state();
    const ControlOutput a = own.update(ref, x);
    const ControlOutput b = plain.update(ref, x);
    const ControlOutput h = halved.update(ref, x);
    own.report_applied(a.force);
    halved.report_applied(0.5 * h.force);
    EXPECT_EQ(a.force, b.force) << k;
    differed = differed || (h.force - b.force).norm() > 1e-6;
    plant.step(b.force, Vec4::Zero(), cfg.dt_s);
  }
  EXPECT_TRUE(differed);
  EXPECT_EQ(own.stats().rejected_applied, 0U);
}

}  // namespace
}  // namespace auv::control
