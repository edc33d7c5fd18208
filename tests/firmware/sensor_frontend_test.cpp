#include "auv/firmware/estimation/sensor_frontend.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace {

using auv::firmware::FrontEndConfig;
using auv::firmware::kNsPerMs;
using auv::firmware::SensorFrontEnd;
using auv::firmware::SensorId;
using auv::firmware::SensorStatus;
using auv::firmware::TimeNs;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t idx(SensorId id) {
  return static_cast<std::size_t>(id);
}

/// These tests cover the earlier estimators (hold and model) and the freshness rules; the
/// navigation filter has its own tests (nav_filter_test.cpp). One sample trusts a sensor here
/// (the trust rule has its own tests below).
FrontEndConfig hold_config() {
  FrontEndConfig cfg;
  cfg.velocity_policy = auv::firmware::VelocityPolicy::kHold;
  cfg.plausibility.confirm_samples = 1;
  // The estimator tests jump between poses no vehicle could: rate limits wide open.
  cfg.plausibility.heading_margin_rad = 7.0;
  cfg.plausibility.position_margin_m = 1e4;
  cfg.plausibility.depth_margin_m = 100.0;
  cfg.plausibility.velocity_margin_m_s = 50.0;
  cfg.plausibility.yaw_rate_margin_rad_s = 20.0;
  cfg.plausibility.accel_margin_m_s2 = 100.0;
  return cfg;
}

/// A front-end fed with one valid sample of every sensor at t = 0.
SensorFrontEnd fed_front_end(double heading_rad, double u, double v) {
  SensorFrontEnd fe{hold_config()};
  fe.on_ahrs({0, heading_rad, 0.1});
  fe.on_depth({0, 2.5});
  fe.on_dvl({0, u, v, 0.2, true});
  fe.on_position({0, 10.0, -4.0});
  return fe;
}

// Every field of the estimate comes from the matching sensor sample.
TEST(SensorFrontEnd, EstimateCarriesTheLatestSamples) {
  SensorFrontEnd fe = fed_front_end(0.3, 0.5, -0.25);
  const auto x = fe.estimate(0);
  EXPECT_DOUBLE_EQ(x.pose(0), 10.0);
  EXPECT_DOUBLE_EQ(x.pose(1), -4.0);
  EXPECT_DOUBLE_EQ(x.pose(2), 2.5);
  EXPECT_DOUBLE_EQ(x.pose(3), 0.3);
  EXPECT_DOUBLE_EQ(x.body_vel(0), 0.5);
  EXPECT_DOUBLE_EQ(x.body_vel(1), -0.25);
  EXPECT_DOUBLE_EQ(x.body_vel(2), 0.2);
  EXPECT_DOUBLE_EQ(x.body_vel(3), 0.1);
}

// Between fixes, x and y advance with the DVL velocity rotated by the AHRS heading.
TEST(SensorFrontEnd, DeadReckonsPositionWithHeadingBetweenFixes) {
  const double psi = std::numbers::pi / 2.0;  // facing east: surge moves +y
  SensorFrontEnd fe = fed_front_end(psi, 1.0, 0.5);
  const auto x = fe.estimate(400 * kNsPerMs);
  // inertial velocity = J(psi) [u v] = [-v, u] = [-0.5, 1.0] m/s over 0.4 s
  EXPECT_NEAR(x.pose(0), 10.0 - 0.2, 1e-12);
  EXPECT_NEAR(x.pose(1), -4.0 + 0.4, 1e-12);
}

// Dead reckoning accumulates over steps and follows heading changes step by step.
TEST(SensorFrontEnd, DeadReckoningUsesTheHeadingOfEachStep) {
  SensorFrontEnd fe = fed_front_end(0.0, 1.0, 0.0);
  fe.estimate(100 * kNsPerMs);  // +0.1 m north
  fe.on_ahrs({100 * kNsPerMs, std::numbers::pi / 2.0, 0.0});
  const auto x = fe.estimate(200 * kNsPerMs);  // then +0.1 m east
  EXPECT_NEAR(x.pose(0), 10.1, 1e-12);
  EXPECT_NEAR(x.pose(1), -3.9, 1e-12);
}

// A late-arriving fix resets the estimate to the fix advanced by its latency.
TEST(SensorFrontEnd, LateFixIsAdvancedByItsLatency) {
  SensorFrontEnd fe = fed_front_end(0.0, 1.0, 0.0);
  fe.estimate(300 * kNsPerMs);
  fe.on_position({200 * kNsPerMs, 20.0, 0.0});  // measured 100 ms ago
  const auto x = fe.estimate(300 * kNsPerMs);
  EXPECT_NEAR(x.pose(0), 20.1, 1e-12);
  EXPECT_NEAR(x.pose(1), 0.0, 1e-12);
}

// Losing bottom lock keeps the last valid velocity, reports the DVL degraded, then stale.
TEST(SensorFrontEnd, BottomLockLossHoldsVelocityThenGoesStale) {
  SensorFrontEnd fe = fed_front_end(0.0, 0.7, 0.0);
  EXPECT_FALSE(fe.on_dvl({200 * kNsPerMs, 9.0, 9.0, 9.0, false}));
  EXPECT_EQ(fe.counters(SensorId::kDvl).invalid, 1U);
  fe.on_ahrs({250 * kNsPerMs, 0.0, 0.0});
  fe.on_depth({250 * kNsPerMs, 2.5});
  const auto x = fe.estimate(250 * kNsPerMs);
  EXPECT_DOUBLE_EQ(x.body_vel(0), 0.7);
  const auto h1 = fe.health(250 * kNsPerMs);
  EXPECT_EQ(h1.status[idx(SensorId::kDvl)], SensorStatus::kDegraded);
  EXPECT_TRUE(h1.healthy());
  const auto h2 = fe.health(1001 * kNsPerMs);  // dvl_timeout_ms = 1000 after the last valid one
  EXPECT_EQ(h2.status[idx(SensorId::kDvl)], SensorStatus::kStale);
  EXPECT_NE(h2.failed_required_mask & (1U << idx(SensorId::kDvl)), 0U);
}

// Without a fresh DVL velocity the position is held rather than extrapolated.
TEST(SensorFrontEnd, StaleDvlFreezesDeadReckoning) {
  SensorFrontEnd fe = fed_front_end(0.0, 1.0, 0.0);
  const auto x = fe.estimate(3000 * kNsPerMs);
  EXPECT_NEAR(x.pose(0), 10.0, 1e-12);
}

// Samples with a NaN or going back in time are rejected and counted; the old value stays.
TEST(SensorFrontEnd, NonFiniteAndOutOfOrderSamplesAreRejected) {
  SensorFrontEnd fe = fed_front_end(0.0, 0.0, 0.0);
  EXPECT_FALSE(fe.on_depth({10 * kNsPerMs, kNaN}));
  EXPECT_FALSE(fe.on_ahrs({10 * kNsPerMs, 0.0, std::numeric_limits<double>::infinity()}));
  EXPECT_FALSE(fe.on_dvl({10 * kNsPerMs, kNaN, 0.0, 0.0, true}));
  EXPECT_FALSE(fe.on_position({10 * kNsPerMs, 0.0, kNaN}));
  EXPECT_TRUE(fe.on_depth({20 * kNsPerMs, 3.0}));
  EXPECT_FALSE(fe.on_depth({15 * kNsPerMs, 4.0}));
  EXPECT_EQ(fe.counters(SensorId::kDepth).rejected_non_finite, 1U);
  EXPECT_EQ(fe.counters(SensorId::kDepth).rejected_out_of_order, 1U);
  EXPECT_EQ(fe.counters(SensorId::kAhrs).rejected_non_finite, 1U);
  EXPECT_EQ(fe.counters(SensorId::kDvl).rejected_non_finite, 1U);
  EXPECT_EQ(fe.counters(SensorId::kPosition).rejected_non_finite, 1U);
  const auto x = fe.estimate(20 * kNsPerMs);
  EXPECT_TRUE(x.pose.allFinite());
  EXPECT_TRUE(x.body_vel.allFinite());
  EXPECT_DOUBLE_EQ(x.pose(2), 3.0);
}

// A sensor never heard from is missing; only required ones fail the verdict.
TEST(SensorFrontEnd, MissingSensorFailsOnlyWhenRequired) {
  FrontEndConfig cfg = hold_config();
  cfg.required = {true, false, true, true};
  SensorFrontEnd fe{cfg};
  fe.on_ahrs({0, 0.0, 0.0});
  fe.on_depth({0, 1.0});
  fe.on_dvl({0, 0.0, 0.0, 0.0, true});
  const auto h = fe.health(0);
  EXPECT_EQ(h.status[idx(SensorId::kPosition)], SensorStatus::kMissing);
  EXPECT_TRUE(h.healthy());
  SensorFrontEnd fe2{hold_config()};
  EXPECT_EQ(fe2.health(0).failed_required_mask, 0b1111);
}

// Each sensor goes stale after its own timeout, measured from its sample time.
TEST(SensorFrontEnd, EachSensorHasItsOwnTimeout) {
  SensorFrontEnd fe = fed_front_end(0.0, 0.0, 0.0);
  const auto h = fe.health(150 * kNsPerMs);  // ahrs 100 ms, depth 250 ms
  EXPECT_EQ(h.status[idx(SensorId::kAhrs)], SensorStatus::kStale);
  EXPECT_EQ(h.status[idx(SensorId::kDepth)], SensorStatus::kOk);
  EXPECT_EQ(h.failed_required_mask, 1U << idx(SensorId::kAhrs));
  EXPECT_NEAR(h.age_s[idx(SensorId::kAhrs)], 0.15, 1e-12);
}

// Depth rate is the slope between the last two depth samples.
TEST(SensorFrontEnd, DepthRateFromConsecutiveSamples) {
  SensorFrontEnd fe{hold_config()};
  fe.on_depth({0, 1.0});
  EXPECT_DOUBLE_EQ(fe.depth_rate_m_s(), 0.0);
  fe.on_depth({50 * kNsPerMs, 1.1});
  EXPECT_NEAR(fe.depth_rate_m_s(), 2.0, 1e-9);
}

}  // namespace

namespace {

using auv::firmware::VelocityPolicy;

// A sample the sensor flags invalid (AHRS fault) is counted, not used, and marks it degraded.
TEST(SensorFrontEnd, InvalidFlaggedSampleIsCountedAndNotUsed) {
  SensorFrontEnd fe = fed_front_end(0.3, 0.0, 0.0);
  EXPECT_FALSE(fe.on_ahrs({10 * kNsPerMs, 2.0, 0.0, false}));
  EXPECT_EQ(fe.counters(SensorId::kAhrs).invalid, 1U);
  EXPECT_DOUBLE_EQ(fe.estimate(10 * kNsPerMs).pose(3), 0.3);
  EXPECT_EQ(fe.health(10 * kNsPerMs).status[idx(SensorId::kAhrs)], SensorStatus::kDegraded);
  EXPECT_TRUE(fe.on_ahrs({20 * kNsPerMs, 2.0, 0.0, true}));
  EXPECT_EQ(fe.health(20 * kNsPerMs).status[idx(SensorId::kAhrs)], SensorStatus::kOk);
}

// Model policy: with a drag-free, force-free model the velocity stays; a constant applied force
// accelerates it by F / m over the DVL sample's age.
TEST(SensorFrontEnd, ModelPolicyPropagatesVelocityWithAppliedForce) {
  FrontEndConfig cfg = hold_config();
  cfg.velocity_policy = VelocityPolicy::kModel;
  cfg.model = auv::control::VehicleParams{};
  cfg.model.k_u = cfg.model.k_uu = cfg.model.k_v = cfg.model.k_vv = 0.0;
  cfg.model.k_w = cfg.model.k_ww = cfg.model.k_r = cfg.model.k_rr = 0.0;
  cfg.model.buoyancy_w_n = 0.0;
  SensorFrontEnd fe{cfg};
  fe.on_ahrs({0, 0.0, 0.0});
  fe.on_dvl({0, 0.5, 0.0, 0.0, true});
  fe.record_applied_force(0, auv::control::Vec4(cfg.model.m_u_kg, 0.0, 0.0, 0.0));  // 1 m/s^2
  const auto x = fe.estimate(200 * kNsPerMs);
  EXPECT_NEAR(x.body_vel(0), 0.5 + 0.2, 1e-9);
  EXPECT_NEAR(x.body_vel(1), 0.0, 1e-12);
}

// Hold policy ignores the applied force.
TEST(SensorFrontEnd, HoldPolicyIgnoresAppliedForce) {
  FrontEndConfig cfg = hold_config();
  cfg.velocity_policy = VelocityPolicy::kHold;
  SensorFrontEnd fe{cfg};
  fe.on_dvl({0, 0.5, 0.0, 0.0, true});
  fe.record_applied_force(0, auv::control::Vec4(1000.0, 0.0, 0.0, 0.0));
  EXPECT_DOUBLE_EQ(fe.estimate(200 * kNsPerMs).body_vel(0), 0.5);
}

// ---- Sample admission (time, plausibility, trust) with the shipped rules ----------------------

/// Hold policy with the default PlausibilityConfig (confirm_samples = 2) and its clock at now.
FrontEndConfig admission_config() {
  FrontEndConfig cfg;
  cfg.velocity_policy = VelocityPolicy::kHold;
  return cfg;
}

// A sample stamped after the step time is refused and counted; it does not move the sensor's
// clock, so the real stream (stamped in the past) goes on being accepted.
TEST(SensorAdmission, FutureSampleOnlyCounts) {
  SensorFrontEnd fe{admission_config()};
  fe.begin_step(1000 * kNsPerMs);
  EXPECT_FALSE(fe.on_depth({990 * kNsPerMs, 2.0}));  // candidate
  EXPECT_TRUE(fe.on_depth({995 * kNsPerMs, 2.0}));   // confirmed
  EXPECT_FALSE(fe.on_depth({100'000 * kNsPerMs, 2.0}));
  EXPECT_EQ(fe.counters(SensorId::kDepth).rejected_future, 1U);
  EXPECT_TRUE(fe.on_depth({1000 * kNsPerMs, 2.1}));
  EXPECT_EQ(fe.health(1000 * kNsPerMs).status[idx(SensorId::kDepth)], SensorStatus::kOk);
}

// A sample older than its sensor's timeout on arrival can never be fresh: refused, counted.
TEST(SensorAdmission, SampleOlderThanTimeoutIsRefused) {
  SensorFrontEnd fe{admission_config()};
  fe.begin_step(10'000 * kNsPerMs);
  EXPECT_FALSE(fe.on_depth({10'000 * kNsPerMs - 251 * kNsPerMs, 2.0}));  // depth timeout 250 ms
  EXPECT_EQ(fe.counters(SensorId::kDepth).rejected_too_old, 1U);
  EXPECT_FALSE(fe.on_ahrs({0, 0.0, 0.0}));
  EXPECT_EQ(fe.counters(SensorId::kAhrs).rejected_too_old, 1U);
}

// One stray sample never makes a missing sensor usable; two consistent ones do, two
// inconsistent ones do not (the first is replaced, counted).
TEST(SensorAdmission, MissingSensorNeedsTwoConsistentSamples) {
  SensorFrontEnd fe{admission_config()};
  fe.begin_step(1000 * kNsPerMs);
  EXPECT_FALSE(fe.on_depth({900 * kNsPerMs, 250.0}));
  EXPECT_EQ(fe.health(1000 * kNsPerMs).status[idx(SensorId::kDepth)], SensorStatus::kMissing);
  EXPECT_FALSE(fe.on_depth({950 * kNsPerMs, 3.0}));  // 247 m in 50 ms: not the same vehicle
  EXPECT_EQ(fe.counters(SensorId::kDepth).unconfirmed, 1U);
  EXPECT_EQ(fe.health(1000 * kNsPerMs).status[idx(SensorId::kDepth)], SensorStatus::kMissing);
  EXPECT_TRUE(fe.on_depth({1000 * kNsPerMs, 3.05}));
  EXPECT_EQ(fe.health(1000 * kNsPerMs).status[idx(SensorId::kDepth)], SensorStatus::kOk);
  EXPECT_DOUBLE_EQ(fe.estimate(1000 * kNsPerMs).pose(2), 3.05);
}

// Values outside the physical envelope (docs/firmware.md, "Sample admission": a depth of 5999 m, a
// DVL u of -4.096 m/s, a huge finite velocity) are refused, counted, mark the sensor degraded
// (confirm_samples of them in a row), and never reach the estimate; the next valid sample clears
// the degradation.
TEST(SensorAdmission, ImplausibleValuesAreRefusedAndDegrade) {
  FrontEndConfig cfg = admission_config();
  cfg.velocity_policy = VelocityPolicy::kFilter;
  SensorFrontEnd fe{cfg};
  fe.begin_step(1000 * kNsPerMs);
  fe.on_depth({950 * kNsPerMs, 2.0});
  ASSERT_TRUE(fe.on_depth({1000 * kNsPerMs, 2.0}));
  fe.on_dvl({700 * kNsPerMs, 0.2, 0.0, 0.0, true});
  ASSERT_TRUE(fe.on_dvl({1000 * kNsPerMs, 0.2, 0.0, 0.0, true}));
  fe.begin_step(1050 * kNsPerMs);
  EXPECT_FALSE(fe.on_depth({1050 * kNsPerMs, 5999.0}));
  // One refused sample only counts (a stray frame must not degrade the sensor)...
  EXPECT_EQ(fe.health(1050 * kNsPerMs).status[idx(SensorId::kDepth)], SensorStatus::kOk);
  // ...confirm_samples of them in a row do.
  EXPECT_FALSE(fe.on_depth({1050 * kNsPerMs, 5999.0}));
  EXPECT_FALSE(fe.on_dvl({1050 * kNsPerMs, -4.096, 0.0, 0.0, true, /*clipped=*/true}));
  EXPECT_FALSE(fe.on_dvl({1050 * kNsPerMs, 1e300, 0.0, 0.0, true}));
  EXPECT_FALSE(fe.on_dvl({1050 * kNsPerMs, 0.2, 6.5, 0.0, true}));  // beyond speed_max_m_s
  EXPECT_EQ(fe.counters(SensorId::kDepth).rejected_implausible, 2U);
  EXPECT_EQ(fe.counters(SensorId::kDvl).rejected_implausible, 3U);
  const auto h = fe.health(1050 * kNsPerMs);
  EXPECT_EQ(h.status[idx(SensorId::kDepth)], SensorStatus::kDegraded);
  EXPECT_EQ(h.status[idx(SensorId::kDvl)], SensorStatus::kDegraded);
  const auto x = fe.estimate(1050 * kNsPerMs);
  EXPECT_TRUE(x.pose.allFinite());
  EXPECT_TRUE(x.body_vel.allFinite());
  fe.begin_step(1060 * kNsPerMs);
  EXPECT_TRUE(fe.on_depth({1060 * kNsPerMs, 2.01}));
  EXPECT_EQ(fe.health(1060 * kNsPerMs).status[idx(SensorId::kDepth)], SensorStatus::kOk);
}

// A stray DVL sample that passed every check (believable time and value), withdrawn when the link
// shows its frame was a stray: the front end's reference and order are as before it, the filter's
// pending measurement is taken back, and the sender's next sample (behind the stray in time, and
// inconsistent with it) is admitted and reaches the filter.
TEST(SensorAdmission, AWithdrawnStrayLeavesNoTraceAndTheSendersNextSampleIsTaken) {
  FrontEndConfig cfg = admission_config();
  cfg.velocity_policy = VelocityPolicy::kFilter;
  cfg.plausibility.velocity_margin_m_s = 0.3;
  SensorFrontEnd fe{cfg};
  fe.begin_step(1000 * kNsPerMs);
  fe.on_dvl({700 * kNsPerMs, 0.2, 0.0, 0.0, true});
  ASSERT_TRUE(fe.on_dvl({1000 * kNsPerMs, 0.2, 0.0, 0.0, true}));
  fe.begin_step(1050 * kNsPerMs);
  ASSERT_TRUE(fe.on_dvl({1040 * kNsPerMs, 0.9, 0.0, 0.0, true}));  // the stray: admitted
  const auto& nav = fe.nav_filter().counters();
  const std::size_t dvl = static_cast<std::size_t>(auv::firmware::NavAid::kDvl);
  // Against the stray, the sender's next one is out of order (and 0.7 m/s off).
  {
    SensorFrontEnd copy = fe;
    copy.begin_step(1100 * kNsPerMs);
    EXPECT_FALSE(copy.on_dvl({1030 * kNsPerMs, 0.2, 0.0, 0.0, true}));
  }
  EXPECT_FALSE(fe.withdraw_last(SensorId::kDvl, 1041 * kNsPerMs));   // not the stray's time
  EXPECT_FALSE(fe.withdraw_last(SensorId::kAhrs, 1040 * kNsPerMs));  // not supported
  ASSERT_TRUE(fe.withdraw_last(SensorId::kDvl, 1040 * kNsPerMs));
  EXPECT_FALSE(fe.withdraw_last(SensorId::kDvl, 1040 * kNsPerMs));  // once
  EXPECT_EQ(fe.counters(SensorId::kDvl).withdrawn, 1U);
  EXPECT_EQ(nav.withdrawn[dvl], 1U);
  fe.begin_step(1100 * kNsPerMs);
  EXPECT_TRUE(fe.on_dvl({1030 * kNsPerMs, 0.2, 0.0, 0.0, true}));
  EXPECT_EQ(nav.rejected_order[dvl], 0U);  // the filter took it too
}

// A sample the time and order rules refuse changes nothing, so the sample before it stays the
// one a withdrawal takes back (a stray's withdrawal once found its undo overwritten by another
// stray that was refused as too old).
TEST(SensorAdmission, ASampleTheTimeRulesRefuseLeavesTheLastOneWithdrawable) {
  FrontEndConfig cfg = admission_config();
  cfg.plausibility.velocity_margin_m_s = 0.3;
  SensorFrontEnd fe{cfg};
  fe.begin_step(1000 * kNsPerMs);
  fe.on_dvl({700 * kNsPerMs, 0.2, 0.0, 0.0, true});
  ASSERT_TRUE(fe.on_dvl({1000 * kNsPerMs, 0.2, 0.0, 0.0, true}));
  fe.begin_step(1050 * kNsPerMs);
  ASSERT_TRUE(fe.on_dvl({1040 * kNsPerMs, 0.9, 0.0, 0.0, true}));   // the stray
  EXPECT_FALSE(fe.on_dvl({1060 * kNsPerMs, 0.2, 0.0, 0.0, true}));  // future
  EXPECT_FALSE(fe.on_dvl({10 * kNsPerMs, 0.2, 0.0, 0.0, true}));    // too old
  EXPECT_FALSE(fe.on_dvl({1020 * kNsPerMs, 0.2, 0.0, 0.0, true}));  // behind the stray
  EXPECT_TRUE(fe.withdraw_last(SensorId::kDvl, 1040 * kNsPerMs));
  EXPECT_TRUE(fe.on_dvl({1030 * kNsPerMs, 0.2, 0.0, 0.0, true}));
}

// Two different DVL frames with one counter (docs/protocol.md, "Counter"): the link cannot tell
// the stray, the front end keeps the sample nearer the reference before the first. A stray first
// is withdrawn (with its filter measurement) and the sender's sample admitted; a stray second is
// refused and counted. A contest on another sample's time decides nothing.
TEST(SensorAdmission, AContestedCounterKeepsTheSampleNearerTheReference) {
  FrontEndConfig cfg = admission_config();
  cfg.velocity_policy = VelocityPolicy::kFilter;
  cfg.plausibility.velocity_margin_m_s = 0.3;
  const std::size_t dvl = static_cast<std::size_t>(auv::firmware::NavAid::kDvl);
  const auto started = [&cfg]() {
    SensorFrontEnd fe{cfg};
    fe.begin_step(1000 * kNsPerMs);
    fe.on_dvl({700 * kNsPerMs, 0.2, 0.0, 0.0, true});
    EXPECT_TRUE(fe.on_dvl({1000 * kNsPerMs, 0.2, 0.0, 0.0, true}));
    fe.begin_step(1050 * kNsPerMs);
    return fe;
  };
  {  // the stray first
    SensorFrontEnd fe = started();
    ASSERT_TRUE(fe.on_dvl({1040 * kNsPerMs, 0.9, 0.0, 0.0, true}));
    fe.contest_last(SensorId::kDvl, 1040 * kNsPerMs);
    EXPECT_TRUE(fe.on_dvl({1030 * kNsPerMs, 0.21, 0.0, 0.0, true}));  // behind the stray
    EXPECT_EQ(fe.counters(SensorId::kDvl).withdrawn, 1U);
    EXPECT_EQ(fe.counters(SensorId::kDvl).contested, 0U);
    EXPECT_EQ(fe.nav_filter().counters().withdrawn[dvl], 1U);
    EXPECT_EQ(fe.nav_filter().counters().rejected_order[dvl], 0U);
  }
  {  // the stray second
    SensorFrontEnd fe = started();
    ASSERT_TRUE(fe.on_dvl({1040 * kNsPerMs, 0.21, 0.0, 0.0, true}));
    fe.contest_last(SensorId::kDvl, 1040 * kNsPerMs);
    EXPECT_FALSE(fe.on_dvl({1045 * kNsPerMs, 0.6, 0.0, 0.0, true}));  // inside the rate limit
    EXPECT_EQ(fe.counters(SensorId::kDvl).contested, 1U);
    EXPECT_EQ(fe.counters(SensorId::kDvl).withdrawn, 0U);
    EXPECT_EQ(fe.counters(SensorId::kDvl).rejected_implausible, 0U);
    EXPECT_EQ(fe.counters(SensorId::kDvl).accepted, 2U);
    // The contest was for that one sample: the next is judged by the rules alone.
    EXPECT_TRUE(fe.on_dvl({1048 * kNsPerMs, 0.6, 0.0, 0.0, true}));
  }
  {  // not the contested sample's time: nothing decided
    SensorFrontEnd fe = started();
    ASSERT_TRUE(fe.on_dvl({1040 * kNsPerMs, 0.21, 0.0, 0.0, true}));
    fe.contest_last(SensorId::kDvl, 1041 * kNsPerMs);
    EXPECT_TRUE(fe.on_dvl({1045 * kNsPerMs, 0.6, 0.0, 0.0, true}));
    EXPECT_EQ(fe.counters(SensorId::kDvl).contested + fe.counters(SensorId::kDvl).withdrawn, 0U);
  }
}

// The AhrsMotion stream has its own order and rate-limit reference: a stray acceleration that
// passed them is withdrawn (with its IMU instant in the filter), so the sender's samples behind it
// in time are admitted; and of two frames with one counter the one nearer the reference is kept.
TEST(SensorAdmission, AStrayAccelerationIsWithdrawnOrLosesItsContest) {
  FrontEndConfig cfg = admission_config();
  cfg.velocity_policy = VelocityPolicy::kFilter;
  SensorFrontEnd fe{cfg};
  fe.begin_step(1000 * kNsPerMs);
  ASSERT_TRUE(fe.on_ahrs_motion({970 * kNsPerMs, 0.0, 0.0, 0.0, true}));
  ASSERT_TRUE(fe.on_ahrs_motion({985 * kNsPerMs, 10.0, 0.0, 0.0, true}));  // the stray
  {
    SensorFrontEnd copy = fe;
    EXPECT_FALSE(copy.on_ahrs_motion({980 * kNsPerMs, 0.1, 0.0, 0.0, true}));  // behind it
  }
  EXPECT_FALSE(fe.withdraw_last_motion(986 * kNsPerMs));
  ASSERT_TRUE(fe.withdraw_last_motion(985 * kNsPerMs));
  EXPECT_FALSE(fe.withdraw_last_motion(985 * kNsPerMs));  // once
  EXPECT_EQ(fe.motion_counters().withdrawn, 1U);
  EXPECT_EQ(fe.nav_filter().counters().accel_withdrawn, 1U);
  const std::uint64_t imu_rejected = fe.nav_filter().counters().imu_rejected;
  EXPECT_TRUE(fe.on_ahrs_motion({980 * kNsPerMs, 0.1, 0.0, 0.0, true}));
  EXPECT_EQ(fe.nav_filter().counters().imu_rejected, imu_rejected);  // the filter took it too

  ASSERT_TRUE(fe.on_ahrs_motion({990 * kNsPerMs, 0.2, 0.0, 0.0, true}));
  fe.contest_last_motion(990 * kNsPerMs);
  EXPECT_FALSE(fe.on_ahrs_motion({995 * kNsPerMs, 8.0, 0.0, 0.0, true}));  // the stray second
  EXPECT_EQ(fe.motion_counters().contested, 1U);
  ASSERT_TRUE(fe.on_ahrs_motion({1000 * kNsPerMs, 8.0, 0.0, 0.0, true}));  // the stray first
  fe.contest_last_motion(1000 * kNsPerMs);
  EXPECT_TRUE(fe.on_ahrs_motion({998 * kNsPerMs, 0.3, 0.0, 0.0, true}));
  EXPECT_EQ(fe.motion_counters().withdrawn, 2U);
  EXPECT_EQ(fe.motion_counters().contested, 1U);
}

// Rate limits: a trusted depth cannot jump 10 m in 50 ms; a heading may wrap through +-pi.
TEST(SensorAdmission, RateLimitsRefuseJumpsButNotWraps) {
  SensorFrontEnd fe{admission_config()};
  fe.begin_step(1000 * kNsPerMs);
  fe.on_depth({950 * kNsPerMs, 2.0});
  ASSERT_TRUE(fe.on_depth({1000 * kNsPerMs, 2.0}));
  fe.begin_step(1050 * kNsPerMs);
  EXPECT_FALSE(fe.on_depth({1050 * kNsPerMs, 12.0}));
  EXPECT_TRUE(fe.on_depth({1050 * kNsPerMs, 2.1}));
  fe.on_ahrs({1040 * kNsPerMs, 3.1, 0.0});
  ASSERT_TRUE(fe.on_ahrs({1045 * kNsPerMs, 3.12, 0.0}));
  EXPECT_TRUE(fe.on_ahrs({1050 * kNsPerMs, -3.13, 0.0}));  // 0.03 rad across the wrap
  EXPECT_FALSE(fe.on_ahrs({1050 * kNsPerMs, 0.0, 0.0}));   // pi rad in no time
}

// Every signal that drives the estimate is rate-limited, the acceleration and the yaw rate
// included: AhrsMotion cannot go from 0 to 19.9 m/s^2 (inside the 20 m/s^2 envelope) in 10 ms
// (1500 m/s^3 x 10 ms + 1 m/s^2 = 16 m/s^2), a change the thrusters can make is admitted, and a
// refused sample never becomes the reference; the yaw rate cannot jump 0 -> 16 rad/s.
TEST(SensorAdmission, AccelerationAndYawRateAreRateLimited) {
  SensorFrontEnd fe{admission_config()};
  fe.begin_step(1000 * kNsPerMs);
  ASSERT_TRUE(fe.on_ahrs_motion({970 * kNsPerMs, 0.0, 0.0, 0.0, true}));
  EXPECT_FALSE(fe.on_ahrs_motion({980 * kNsPerMs, 19.9, 0.0, 0.0, true}));
  EXPECT_FALSE(fe.on_ahrs_motion({975 * kNsPerMs, 0.0, 0.0, -19.9, true}));  // 8.5 m/s^2 in 5 ms
  EXPECT_EQ(fe.motion_counters().rejected_implausible, 2U);
  EXPECT_TRUE(fe.on_ahrs_motion({990 * kNsPerMs, 12.0, -3.0, 0.5, true}));  // from 0, 20 ms
  EXPECT_TRUE(fe.on_ahrs_motion({1000 * kNsPerMs, 19.9, -3.0, 0.5, true}));
  EXPECT_EQ(fe.motion_counters().accepted, 3U);
  // No admitted sample within the AHRS timeout: the next one is the new reference.
  fe.begin_step(2000 * kNsPerMs);
  EXPECT_TRUE(fe.on_ahrs_motion({2000 * kNsPerMs, -19.9, 0.0, 0.0, true}));

  fe.on_ahrs({1980 * kNsPerMs, 0.1, 0.0});
  ASSERT_TRUE(fe.on_ahrs({1990 * kNsPerMs, 0.1, 0.0}));
  EXPECT_FALSE(fe.on_ahrs({2000 * kNsPerMs, 0.1, 16.0}));
  EXPECT_TRUE(fe.on_ahrs({2000 * kNsPerMs, 0.1, 1.0}));  // 100 rad/s^2 x 10 ms + 0.2 rad/s
  EXPECT_EQ(fe.counters(SensorId::kAhrs).rejected_implausible, 1U);
}

// After the clock runs backwards (without the loop's reset), an old sample's age would be
// negative: the sensor is stale, never fresh.
TEST(SensorAdmission, NegativeAgeIsStaleNotFresh) {
  SensorFrontEnd fe{admission_config()};
  fe.begin_step(100'000 * kNsPerMs);
  fe.on_depth({99'990 * kNsPerMs, 2.0});
  ASSERT_TRUE(fe.on_depth({100'000 * kNsPerMs, 2.0}));
  const auto h = fe.health(1000 * kNsPerMs);
  EXPECT_EQ(h.status[idx(SensorId::kDepth)], SensorStatus::kStale);
  EXPECT_FALSE(h.healthy());
}

}  // namespace
