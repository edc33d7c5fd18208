// ThrusterModel's lag identification (docs/firmware.md, "Thruster lag model"): driven through its
// public API by a synthetic first-order thruster plant, with ESC telemetry every other period as
// the simulator sends it.
#include "auv/firmware/estimation/thruster_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "auv/firmware/report/loop_events.hpp"

namespace {

using auv::firmware::LagEstimate;
using auv::firmware::LagGroup;
using auv::firmware::ThrustAllocator;
using auv::firmware::ThrusterModel;
using auv::firmware::ThrusterModelConfig;
using auv::firmware::ThrustVec;
using auv::firmware::TimeNs;

constexpr double kPeriodS = 0.05;
constexpr TimeNs kPeriodNs = 50'000'000;
constexpr double kMaxN = 1500.0;

auv::vehicle::AllocationConfig layout() {
  return auv::vehicle::cyclops_default_allocation(kMaxN);
}

ThrusterModelConfig config() {
  ThrusterModelConfig c;
  c.time_constant_s = 0.05;
  c.lag_compensation = true;
  c.identify_from_acceleration = false;
  return c;
}

/// A first-order plant per thruster (exact discretization over the held setpoint) driving the
/// model; telemetry (with Gaussian noise) every other period, like the simulator's 100 ms.
struct Bench {
  ThrustAllocator alloc{layout()};
  ThrusterModel model;
  double plant_tau_s;
  ThrustVec plant_n;
  std::mt19937 rng{7};
  std::normal_distribution<double> gauss{0.0, 1.0};
  double noise_n = 0.0;
  bool send_telemetry = true;
  TimeNs now_ns = 0;
  int step = 0;

  Bench(const ThrusterModelConfig& cfg, double tau_s)
      : model(cfg, alloc, kPeriodS), plant_tau_s(tau_s) {
    plant_n.setZero(static_cast<Eigen::Index>(alloc.count()));
  }

  /// One period: telemetry of the plant now, a changing allocated thrust led by the model, the
  /// plant advanced over the period under the setpoint.
  void run(int steps) {
    for (int s = 0; s < steps; ++s, ++step) {
      if (send_telemetry && step % 2 == 0) {
        for (std::size_t k = 0; k < alloc.count(); ++k)
          model.on_telemetry(k, plant_n(static_cast<Eigen::Index>(k)) + noise_n * gauss(rng), true,
                             now_ns);
      }
      ThrustVec alloc_n = plant_n;
      for (Eigen::Index k = 0; k < alloc_n.size(); ++k) {
        const double t = step * kPeriodS;
        alloc_n(k) = 150.0 * std::sin(2.0 * t + static_cast<double>(k)) +
                     60.0 * ((step / 3 + k) % 2 == 0 ? 1.0 : -1.0) + 20.0 * gauss(rng);
      }
      const ThrustVec sp = model.compensate(alloc_n, now_ns);
      (void)model.apply(sp, now_ns);
      const double d = std::exp(-kPeriodS / plant_tau_s);
      for (Eigen::Index k = 0; k < plant_n.size(); ++k)
        plant_n(k) = sp(k) + (plant_n(k) - sp(k)) * d;
      now_ns += kPeriodNs;
    }
  }
};

// The estimator converges to the plant's time constant from noisy telemetry, in both groups,
// whatever the prior, across the uncertainty range and beyond its ends.
TEST(ThrusterLagId, ConvergesToTheTelemetryLagForSeveralTimeConstants) {
  for (const double tau : {0.02, 0.03, 0.05, 0.08, 0.13, 0.2, 0.3}) {
    Bench b(config(), tau);
    b.noise_n = 2.0;
    b.run(800);  // 40 s
    for (const LagGroup g : {LagGroup::kHeave, LagGroup::kHorizontal}) {
      const LagEstimate& e = b.model.estimate(g);
      EXPECT_TRUE(e.identified) << tau;
      EXPECT_FALSE(e.from_acceleration);
      EXPECT_NEAR(e.tau_s, tau, 0.08 * tau) << "plant " << tau << " group " << to_string(g);
      EXPECT_LE(e.lower_s, tau * 1.1);
      EXPECT_GE(e.upper_s, tau / 1.1);
      EXPECT_GT(e.confidence, 0.5);
    }
  }
}

// The lead never over-leads the plausible range: its gain keeps the telemetry loop's pole
// d - (1 - d) c within lead_pole_bound for the fastest plausible thruster (safe_s), and safe_s is
// at or below the true lag.
TEST(ThrusterLagId, LeadGainIsCappedForTheFastestPlausibleThruster) {
  for (const double tau : {0.025, 0.05, 0.2}) {
    Bench b(config(), tau);
    b.run(800);
    const LagEstimate& e = b.model.estimate(LagGroup::kHorizontal);
    ASSERT_TRUE(e.identified);
    EXPECT_LE(e.safe_s, tau);
    const double d = std::exp(-kPeriodS / e.safe_s);
    EXPECT_GE(d - (1.0 - d) * e.lead_gain, -config().lead_pole_bound - 1e-9);
    const double dp = std::exp(-kPeriodS / tau);
    EXPECT_LT(std::abs(dp - (1.0 - dp) * e.lead_gain), 1.0) << tau;
  }
}

// Non-finite, beyond-the-limit and inconsistent telemetry is refused and counted, and leaves the
// estimate where good telemetry puts it.
TEST(ThrusterLagId, RefusesAbsurdTelemetryAndCountsIt) {
  Bench b(config(), 0.1);
  b.run(400);
  b.send_telemetry = false;  // only the absurd values below
  b.model.on_telemetry(0, std::numeric_limits<double>::quiet_NaN(), true, b.now_ns);
  b.run(1);
  b.model.on_telemetry(1, 1e6, true, b.now_ns);  // beyond the 1500 N limit
  b.run(1);
  EXPECT_EQ(b.model.counters().telemetry_rejected, 1U);
  EXPECT_EQ(b.model.counters().telemetry_implausible, 1U);
  // Within the limit but far from every model's prediction and the setpoint: inconsistent.
  const double sp = b.model.thrust_n()(2);
  b.model.on_telemetry(2, sp > 0.0 ? -kMaxN : kMaxN, true, b.now_ns - kPeriodNs / 2);
  b.run(1);
  EXPECT_EQ(b.model.counters().telemetry_inconsistent, 1U);
  b.send_telemetry = true;
  b.run(400);
  EXPECT_TRUE(b.model.estimate(LagGroup::kHorizontal).identified);
  EXPECT_NEAR(b.model.estimate(LagGroup::kHorizontal).tau_s, 0.1, 0.008);
  EXPECT_EQ(b.model.counters().telemetry_failed, 0U);
}

// Once the lag is identified from telemetry, a value the identified lag cannot produce is refused
// (counted) even when some model of the whole grid, or the setpoint, could explain it: a stray
// frame that passed the link check never resets the model (docs/firmware.md, "Thruster lag
// model"). Before this rule a value anywhere between the grid's predictions, plus 10 % of the
// limit, was obeyed.
TEST(ThrusterLagId, OnceIdentifiedAValueOffTheIdentifiedLagIsRefused) {
  Bench b(config(), 0.05);
  b.run(400);
  ASSERT_TRUE(b.model.estimate(LagGroup::kHorizontal).identified);
  b.send_telemetry = false;
  const std::uint64_t used = b.model.counters().telemetry_used;
  // 100 N off the thruster's true thrust: inside the old window (the grid's hull and 150 N).
  b.model.on_telemetry(2, b.plant_n(2) + 100.0, true, b.now_ns);
  b.run(1);
  EXPECT_EQ(b.model.counters().telemetry_inconsistent, 1U);
  EXPECT_EQ(b.model.counters().telemetry_used, used);
  // The genuine value is used.
  b.model.on_telemetry(2, b.plant_n(2), true, b.now_ns);
  b.run(1);
  EXPECT_EQ(b.model.counters().telemetry_used, used + 1);
  EXPECT_EQ(b.model.counters().telemetry_inconsistent, 1U);
}

// Two values for one thruster in one step (an ESC sends one a cycle): the one the identified lag
// explains is kept whatever the order, the other counted as a duplicate.
TEST(ThrusterLagId, OfTwoValuesInOneStepTheConsistentOneIsKept) {
  for (const bool stray_last : {false, true}) {
    Bench b(config(), 0.05);
    b.run(400);
    b.send_telemetry = false;
    const std::uint64_t used = b.model.counters().telemetry_used;
    const double genuine = b.plant_n(3);
    const double stray = genuine + 400.0;
    b.model.on_telemetry(3, stray_last ? genuine : stray, true, b.now_ns);
    b.model.on_telemetry(3, stray_last ? stray : genuine, true, b.now_ns);
    b.run(1);
    EXPECT_EQ(b.model.counters().telemetry_duplicates, 1U) << stray_last;
    EXPECT_EQ(b.model.counters().telemetry_used, used + 1) << stray_last;
    EXPECT_EQ(b.model.counters().telemetry_inconsistent, 0U) << stray_last;
  }
}

// A thruster whose telemetry stays outside what a first-order lag of its setpoints can give is
// not reporting its thrust: after kLagTelemetryFailCount refusals in a row its telemetry is
// marked failed, counted, and ignored (the model runs from the setpoints); it is trusted again
// after kLagTelemetryRecoverCount values consistent with that model.
TEST(ThrusterLagId, PersistentlyInconsistentTelemetryMarksTheThrusterFailed) {
  Bench b(config(), 0.05);
  b.run(10);
  b.send_telemetry = false;
  const std::uint64_t used = b.model.counters().telemetry_used;
  for (int i = 0; i < 3 * auv::firmware::kLagTelemetryFailCount; ++i) {
    const double m = b.model.thrust_n()(0);
    b.model.on_telemetry(0, m > 0.0 ? -1400.0 : 1400.0, true, b.now_ns);
    b.run(1);
  }
  EXPECT_TRUE(b.model.telemetry_failed(0));
  EXPECT_FALSE(b.model.telemetry_failed(1));
  EXPECT_EQ(b.model.counters().telemetry_failed, 1U);
  EXPECT_EQ(b.model.counters().telemetry_inconsistent,
            static_cast<std::uint64_t>(auv::firmware::kLagTelemetryFailCount));
  EXPECT_EQ(b.model.counters().telemetry_ignored,
            static_cast<std::uint64_t>(2 * auv::firmware::kLagTelemetryFailCount));
  EXPECT_EQ(b.model.counters().telemetry_used, used);  // not one absurd value obeyed
  // Good telemetry again: trusted after kLagTelemetryRecoverCount consistent values.
  b.send_telemetry = true;
  b.run(4 * auv::firmware::kLagTelemetryRecoverCount);
  EXPECT_FALSE(b.model.telemetry_failed(0));
  EXPECT_EQ(b.model.counters().telemetry_recovered, 1U);
}

// Without telemetry (and without the acceleration path) the prior is used with the lead capped
// for the uncertainty range's minimum; when telemetry stops, the scores forget and the model
// falls back to the prior.
TEST(ThrusterLagId, FallsBackToThePriorWithoutTelemetry) {
  ThrusterModelConfig cfg = config();
  Bench none(cfg, 0.15);
  none.send_telemetry = false;
  none.run(400);
  const LagEstimate& e = none.model.estimate(LagGroup::kHorizontal);
  EXPECT_FALSE(e.identified);
  EXPECT_DOUBLE_EQ(e.tau_s, cfg.time_constant_s);
  EXPECT_DOUBLE_EQ(e.safe_s, cfg.time_constant_min_s);
  const double d = std::exp(-kPeriodS / cfg.time_constant_min_s);
  EXPECT_NEAR(e.lead_gain, (cfg.lead_pole_bound + d) / (1.0 - d), 1e-12);

  Bench stops(cfg, 0.15);
  stops.run(400);
  ASSERT_TRUE(stops.model.estimate(LagGroup::kHorizontal).identified);
  stops.send_telemetry = false;
  stops.run(static_cast<int>(5.0 * cfg.id_memory_s / kPeriodS));
  EXPECT_FALSE(stops.model.estimate(LagGroup::kHorizontal).identified);
  EXPECT_DOUBLE_EQ(stops.model.estimate(LagGroup::kHorizontal).tau_s, cfg.time_constant_s);

  cfg.use_telemetry = false;
  Bench off(cfg, 0.15);
  off.run(400);
  EXPECT_FALSE(off.model.estimate(LagGroup::kHeave).identified);
  EXPECT_EQ(off.model.counters().telemetry_used, 0U);
}

// Without telemetry, the acceleration the vehicle shows (here the plant's force over a unit
// mass, as the filter would measure it) identifies the lag.
TEST(ThrusterLagId, IdentifiesTheLagFromTheAccelerationWithoutTelemetry) {
  ThrusterModelConfig cfg = config();
  cfg.identify_from_acceleration = true;
  cfg.use_telemetry = false;
  for (const double tau : {0.03, 0.1, 0.2}) {
    ThrustAllocator alloc{layout()};
    ThrusterModel model(cfg, alloc, kPeriodS);
    ThrustVec plant_n = ThrustVec::Zero(static_cast<Eigen::Index>(alloc.count()));
    std::mt19937 rng{3};
    std::normal_distribution<double> gauss{0.0, 1.0};
    // The filter hands over the period before last (fully measured).
    auv::control::Vec4 mean_force = auv::control::Vec4::Zero();
    auv::control::Vec4 settled_force = auv::control::Vec4::Zero();
    TimeNs now = 0;
    for (int step = 0; step < 800; ++step, now += kPeriodNs) {
      model.observe_acceleration(settled_force, auv::control::Vec4::Zero(), step > 1, now);
      settled_force = mean_force;
      ThrustVec a = plant_n;
      for (Eigen::Index k = 0; k < a.size(); ++k)
        a(k) = 100.0 * std::sin(1.3 * step * kPeriodS + static_cast<double>(k)) + 50.0 * gauss(rng);
      const ThrustVec sp = model.compensate(a, now);
      (void)model.apply(sp, now);
      // The plant's mean thrust over the period (what a mean acceleration measures).
      const double d = std::exp(-kPeriodS / tau);
      const double w = tau / kPeriodS * (1.0 - d);
      ThrustVec mean = sp + (plant_n - sp) * w;
      plant_n = sp + (plant_n - sp) * d;
      mean_force = alloc.matrix() * mean;
    }
    const LagEstimate& e = model.estimate(LagGroup::kHorizontal);
    EXPECT_TRUE(e.identified) << tau;
    EXPECT_TRUE(e.from_acceleration);
    EXPECT_NEAR(e.tau_s, tau, 0.15 * tau) << tau;
  }
}

}  // namespace

namespace {

// auv-fw's log line when a group's lag source changes names the group, the time constant in use,
// its source, the plausible interval, the confidence and the lead gain.
TEST(ThrusterLagId, SourceChangeLogLineSaysWhatIsInUse) {
  auv::firmware::LoopEvent e;
  e.kind = auv::firmware::LoopEventKind::kThrusterLag;
  e.time_ns = 2'500'000'000;
  e.lag_group = static_cast<std::uint8_t>(LagGroup::kHorizontal);
  e.lag_source = 1;
  e.lag_tau_ms = 31.2;
  e.lag_lower_ms = 25.9;
  e.lag_upper_ms = 37.3;
  e.lag_confidence = 0.8;
  e.lag_lead_gain = 0.91;
  char line[256];
  (void)auv::firmware::format_event(e, line, sizeof line);
  EXPECT_STREQ(line,
               "auv-fw: t=2.500 s thruster lag horizontal: 31.2 ms from telemetry (plausible "
               "25.9-37.3 ms, confidence 0.80, lead gain 0.91)");
}

}  // namespace

namespace {

/// A turning vehicle (the Cyclops's masses with added mass and its drag, 4-DOF with the Coriolis
/// and added-mass coupling of surge, sway and yaw) driven by first-order thrusters at 1 ms: the
/// mean acceleration over each period and the velocity at its end, as the filter measures them.
struct TurningVehicle {
  static constexpr double kMu = 391.5, kMv = 693.6, kMw = 639.6, kIr = 135.7;
  ThrustAllocator alloc{layout()};
  double tau_s;
  ThrustVec thrust_n;
  auv::control::Vec4 nu = auv::control::Vec4::Zero();  // u, v, w, r

  explicit TurningVehicle(double tau) : tau_s(tau) {
    thrust_n.setZero(static_cast<Eigen::Index>(alloc.count()));
  }

  /// Advances one control period under the setpoints; returns the mean acceleration.
  auv::control::Vec4 advance(const ThrustVec& sp) {
    constexpr int kTicks = 50;
    const double dt = kPeriodS / kTicks;
    const auv::control::Vec4 start = nu;
    const double decay = std::exp(-dt / tau_s);
    const double weight = tau_s / dt * (1.0 - decay);  // of the tick's start in its mean
    for (int i = 0; i < kTicks; ++i) {
      // The tick's mean thrust (an exact first-order lag), then its end.
      const auv::control::Vec4 f = alloc.matrix() * (sp + (thrust_n - sp) * weight);
      thrust_n = sp + (thrust_n - sp) * decay;
      const double u = nu(0), v = nu(1), w = nu(2), r = nu(3);
      auv::control::Vec4 acc;
      acc(0) = (f(0) + kMv * v * r - (16.0 + 229.4 * std::abs(u)) * u) / kMu;
      acc(1) = (f(1) - kMu * u * r - (131.8 + 328.3 * std::abs(v)) * v) / kMv;
      acc(2) = (f(2) - (65.6 + 296.8 * std::abs(w)) * w) / kMw;
      acc(3) = (f(3) + (kMu - kMv) * u * v - (13.07 + 16.53 * std::abs(r)) * r) / kIr;
      nu += acc * dt;
    }
    return (nu - start) / kPeriodS;
  }
};

// Without telemetry, a vehicle on a spiral (steady surge and yaw rate, so the axes are coupled)
// still identifies the horizontal lag from its acceleration: the fit takes out the coupling
// (before it did, a 200 ms plant came out at 102 ms and the run was 13.6 times the direct loop).
TEST(ThrusterLagId, IdentifiesTheLagOfATurningVehicleFromItsAcceleration) {
  ThrusterModelConfig cfg = config();
  cfg.identify_from_acceleration = true;
  cfg.use_telemetry = false;
  for (const double tau : {0.05, 0.2}) {
    TurningVehicle plant(tau);
    ThrusterModel model(cfg, plant.alloc, kPeriodS);
    std::mt19937 rng{5};
    std::normal_distribution<double> gauss{0.0, 1.0};
    // The filter hands over the period before last (fully measured) and the velocity at its end.
    auv::control::Vec4 mean_acc = auv::control::Vec4::Zero();
    auv::control::Vec4 settled_acc = auv::control::Vec4::Zero();
    auv::control::Vec4 settled_vel = auv::control::Vec4::Zero();
    TimeNs now = 0;
    for (int step = 0; step < 800; ++step, now += kPeriodNs) {
      model.observe_acceleration(settled_acc, settled_vel, step > 1, now);
      settled_acc = mean_acc;
      settled_vel = plant.nu;
      const double t = step * kPeriodS;
      // The spiral's steady force (surge and yaw) and a varying part, as a tracking loop makes.
      auv::control::Vec4 force;
      force << 150.0 + 80.0 * std::sin(0.9 * t) + 30.0 * gauss(rng),
          60.0 * std::sin(1.7 * t + 1.0) + 30.0 * gauss(rng),
          40.0 * std::sin(1.1 * t) + 20.0 * gauss(rng),
          40.0 + 25.0 * std::sin(1.3 * t + 2.0) + 10.0 * gauss(rng);
      const ThrustVec sp = model.compensate(plant.alloc.allocate(force).thrust_n, now);
      (void)model.apply(sp, now);
      mean_acc = plant.advance(sp);
    }
    ASSERT_GT(std::abs(plant.nu(3)), 0.1) << "the vehicle turns";
    const LagEstimate& e = model.estimate(LagGroup::kHorizontal);
    EXPECT_TRUE(e.identified) << tau;
    EXPECT_TRUE(e.from_acceleration);
    EXPECT_NEAR(e.tau_s, tau, 0.15 * tau) << tau;
    EXPECT_NEAR(model.estimate(LagGroup::kHeave).tau_s, tau, 0.15 * tau) << tau;
  }
}

}  // namespace
