// The navigation filter's fusion horizon: samples as old as a long horizon are fused and the
// current-time estimate stays accurate through the output predictor; samples older than the
// horizon are dropped and counted per sensor; the rings hold the worst case the loader admits.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "auv/firmware/estimation/fusion_horizon.hpp"
#include "auv/firmware/estimation/nav_filter.hpp"
#include "auv/firmware/report/loop_events.hpp"
#include "auv/firmware/report/summary.hpp"
#include "loop_harness.hpp"

namespace {

using auv::firmware::kNavRingCapacity;
using auv::firmware::NavAid;
using auv::firmware::NavCounters;
using auv::firmware::NavFilter;
using auv::firmware::NavFilterConfig;
using auv::firmware::NavHealth;
using auv::firmware::NavOutput;
using auv::firmware::TimeNs;

constexpr double kPeriodS = 0.05;

std::size_t aid(NavAid a) {
  return static_cast<std::size_t>(a);
}

TimeNs ns(double s) {
  return static_cast<TimeNs>(std::llround(s * 1e9));
}

/// The paper's spiral in the horizontal plane (radius 1 m, 2 rad/s, heading 0) with a descent:
/// exact kinematics, body frame = NED frame.
struct Circle {
  double x(double t) const { return std::sin(2.0 * t); }
  double y(double t) const { return std::cos(2.0 * t) - 1.0; }
  double z(double t) const { return 0.5 * t; }
  double u(double t) const { return 2.0 * std::cos(2.0 * t); }
  double v(double t) const { return -2.0 * std::sin(2.0 * t); }
};

/// One sensor stream: sample n at n / rate_hz, handed over latency_s later (at the first step at
/// or after that instant).
struct Stream {
  double rate_hz = 3.0;
  double latency_s = 0.06;
  /// Calls f(t) for every sample that arrives in (prev_s, now_s].
  template <class F>
  void due(double prev_s, double now_s, F&& f) const {
    for (auto n = static_cast<std::int64_t>(std::ceil((prev_s - latency_s) * rate_hz + 1e-9));
         static_cast<double>(n) / rate_hz <= now_s - latency_s + 1e-9; ++n) {
      const double t = static_cast<double>(n) / rate_hz;
      if (t >= 0.0) {
        f(t);
      }
    }
  }
};

/// Surge with the thrust reversing every 50 ms control period (the high-gain laws' chatter):
/// d u/dt = +amp_m_s2 on [0.1 k, 0.1 k + 0.05), -amp_m_s2 on [0.1 k + 0.05, 0.1 k + 0.1), so u
/// is a triangle wave between mean_m_s and mean_m_s + 0.05 amp_m_s2 (troughs at 0.1 k), over a
/// descent; exact kinematics, heading 0, body frame = NED frame.
struct AlternatingSurge {
  double amp_m_s2 = 0.5;
  double mean_m_s = 0.3;
  static constexpr double kPeriodS = 0.1;
  static constexpr double kHalfS = 0.05;
  /// The triangle's integral from the start of its period, s in [0, kPeriodS).
  double ramp_area(double s) const {
    if (s < kHalfS) {
      return 0.5 * s * s;
    }
    const double d = kPeriodS - s;
    return 0.5 * kHalfS * kHalfS + (0.5 * kHalfS * kHalfS - 0.5 * d * d);
  }
  double x(double t) const {
    const double n = std::floor(t / kPeriodS);
    const double s = t - n * kPeriodS;
    return mean_m_s * t + amp_m_s2 * (n * kHalfS * kHalfS + ramp_area(s));
  }
  double y(double /*t*/) const { return 0.0; }
  double z(double t) const { return 0.5 * t; }
  double u(double t) const {
    const double s = t - std::floor(t / kPeriodS) * kPeriodS;
    return mean_m_s + amp_m_s2 * (s < kHalfS ? s : kPeriodS - s);
  }
  double v(double /*t*/) const { return 0.0; }
};

/// Feeds every sensor of `c` to the filter, one step per period, and records the current-time
/// estimate's errors after 2 s.
template <class Motion>
struct BasicFeeder {
  Motion c{};
  Stream imu{100.0, 0.005};
  Stream depth{20.0, 0.01};
  Stream dvl{3.0, 0.06};
  Stream fix{3.0, 0.06};
  double noise = 0.0;  ///< 1 = the simulator's default sensor noise
  /// > 0: a DVL sample stamped at t is the true mean body velocity over [t - w/2, t + w/2] (a
  /// ping; heading 0 so it is the displacement over the window / w), else the velocity at t.
  double dvl_window_s = 0.0;
  bool fix_on = true;         ///< false: no position fixes (the velocity aid carries x, y)
  double score_from_s = 2.0;  ///< errors are recorded from here on
  std::mt19937_64 rng{11};
  std::normal_distribution<double> g{0.0, 1.0};
  double max_pos_err = 0.0;
  double max_vel_err = 0.0;
  double sum_pos_err2 = 0.0;
  int samples = 0;

  NavOutput run(NavFilter& f, double from_s, double to_s) {
    NavOutput out;
    const auto steps = static_cast<int>(std::llround((to_s - from_s) / kPeriodS));
    for (int k = 1; k <= steps; ++k) {
      const double now_s = from_s + static_cast<double>(k) * kPeriodS;
      const double prev_s = now_s - kPeriodS;
      const TimeNs now = ns(now_s);
      const double dt = 1.0 / imu.rate_hz;
      imu.due(prev_s, now_s, [&](double t) {
        // The mean acceleration over the IMU's output interval (its delta velocity).
        const Eigen::Vector3d a((c.u(t) - c.u(t - dt)) / dt, (c.v(t) - c.v(t - dt)) / dt, 0.0);
        f.on_gyro(ns(t), 0.002 * noise * g(rng), now);
        f.on_accel(ns(t), a + Eigen::Vector3d(0.006 * g(rng), 0.006 * g(rng), 0.0) * noise, now);
        f.on_heading(ns(t), 0.003 * noise * g(rng), now);
      });
      depth.due(prev_s, now_s,
                [&](double t) { f.on_depth(ns(t), c.z(t) + 0.005 * noise * g(rng), now); });
      dvl.due(prev_s, now_s, [&](double t) {
        const double h = 0.5 * dvl_window_s;
        const Eigen::Vector3d truth =
            h > 0.0 ? Eigen::Vector3d((c.x(t + h) - c.x(t - h)) / dvl_window_s,
                                      (c.y(t + h) - c.y(t - h)) / dvl_window_s, 0.5)
                    : Eigen::Vector3d(c.u(t), c.v(t), 0.5);
        f.on_dvl(ns(t), truth + Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.003 * noise, now);
      });
      fix.due(prev_s, now_s, [&](double t) {
        if (!fix_on) {
          return;
        }
        f.on_position(ns(t), c.x(t) + 0.02 * noise * g(rng), c.y(t) + 0.02 * noise * g(rng), now);
      });
      out = f.step(now);
      if (f.initialised() && now_s > score_from_s) {
        const double ep =
            std::hypot(out.estimate.pose(0) - c.x(now_s), out.estimate.pose(1) - c.y(now_s));
        const double ev = std::hypot(out.estimate.body_vel(0) - c.u(now_s),
                                     out.estimate.body_vel(1) - c.v(now_s));
        max_pos_err = std::max(max_pos_err, ep);
        max_vel_err = std::max(max_vel_err, ev);
        sum_pos_err2 += ep * ep;
        ++samples;
      }
    }
    return out;
  }
  double pos_rms() const {
    return samples > 0 ? std::sqrt(sum_pos_err2 / static_cast<double>(samples))
                       : std::numeric_limits<double>::quiet_NaN();
  }
};

using Feeder = BasicFeeder<Circle>;

NavFilterConfig with_horizon(double delay_ms) {
  NavFilterConfig c;
  c.fusion_delay_ms = delay_ms;
  return c;
}

std::uint64_t all_late(const NavCounters& n) {
  std::uint64_t s = n.imu_rejected_late;
  for (const std::uint64_t v : n.rejected_late) {
    s += v;
  }
  return s;
}

std::uint64_t all_overflow(const NavCounters& n) {
  std::uint64_t s = n.imu_overflow;
  for (const std::uint64_t v : n.overflow) {
    s += v;
  }
  return s;
}

// A DVL and a fix 300 ms late on a 400 ms horizon (the "auto" horizon for them at Ts = 50 ms,
// 300 ms + one period): every sample is fused, none dropped, and the estimate carried 400 ms to
// now on the AHRS's accelerations follows the 2 m/s circle to millimetres.
TEST(NavHorizon, FusesA300MsOldSampleOnA400MsHorizon) {
  NavFilter f(with_horizon(400.0), kPeriodS);
  Feeder feed;
  feed.dvl.latency_s = 0.3;
  feed.fix.latency_s = 0.3;
  const NavOutput out = feed.run(f, 0.0, 20.0);
  ASSERT_TRUE(f.initialised());
  EXPECT_EQ(out.health, NavHealth::kOk);
  EXPECT_EQ(all_late(f.counters()), 0U);
  EXPECT_GE(f.counters().fused[aid(NavAid::kDvl)], 55U);
  EXPECT_GE(f.counters().fused[aid(NavAid::kPosition)], 55U);
  EXPECT_LT(feed.max_pos_err, 0.005);
  EXPECT_LT(feed.max_vel_err, 0.005);
}

// The output predictor over a long horizon stays accurate with realistic sensor noise (accel
// noise and no bias knowledge beyond the filter's own): 450 ms, the longest the 300 ms
// DVL with its 100 ms ping needs (350 ms + 100 ms), against the shipped 60 ms case.
TEST(NavHorizon, OutputPredictorStaysAccurateOverA450MsHorizon) {
  NavFilter shipped(with_horizon(160.0), kPeriodS);
  Feeder near;
  near.noise = 1.0;
  near.run(shipped, 0.0, 30.0);

  NavFilter longer(with_horizon(450.0), kPeriodS);
  Feeder far;
  far.noise = 1.0;
  far.dvl.latency_s = 0.35;
  far.fix.latency_s = 0.3;
  const NavOutput out = far.run(longer, 0.0, 30.0);
  EXPECT_EQ(out.health, NavHealth::kOk);
  EXPECT_EQ(all_late(longer.counters()), 0U);
  EXPECT_LT(far.pos_rms(), 0.01);
  EXPECT_LT(far.max_vel_err, 0.02);
  // The older aiding costs some accuracy, not a different regime.
  EXPECT_LT(far.pos_rms(), 2.0 * near.pos_rms() + 0.001)
      << "450 ms: " << far.pos_rms() << " m, 160 ms: " << near.pos_rms() << " m";
}

// The case: a DVL about 200 ms old on arrival (150 ms latency, mid-ping stamp; here
// 220 ms, clear of the step grid: a sample exactly one period past the horizon is still taken)
// on a 150 ms horizon. Every DVL sample after initialisation is dropped and counted as the
// DVL's, and only the DVL's; the other sensors are fused.
TEST(NavHorizon, SamplesOlderThanTheHorizonAreCountedPerSensor) {
  NavFilter f(with_horizon(150.0), kPeriodS);
  Feeder feed;
  feed.dvl.latency_s = 0.22;
  feed.run(f, 0.0, 10.0);
  ASSERT_TRUE(f.initialised());
  const NavCounters& n = f.counters();
  EXPECT_GE(n.rejected_late[aid(NavAid::kDvl)], 28U);
  EXPECT_EQ(n.fused[aid(NavAid::kDvl)], 0U);
  EXPECT_EQ(n.rejected_late[aid(NavAid::kPosition)], 0U);
  EXPECT_EQ(n.rejected_late[aid(NavAid::kDepth)], 0U);
  EXPECT_EQ(n.rejected_late[aid(NavAid::kHeading)], 0U);
  EXPECT_EQ(n.imu_rejected_late, 0U);
  EXPECT_GT(n.fused[aid(NavAid::kDepth)], 150U);
  // With the horizon covering the age, the same stream is fused.
  NavFilter g(with_horizon(220.0), kPeriodS);
  Feeder again;
  again.dvl.latency_s = 0.22;
  again.run(g, 0.0, 10.0);
  EXPECT_EQ(g.counters().rejected_late[aid(NavAid::kDvl)], 0U);
  EXPECT_GT(g.counters().fused[aid(NavAid::kDvl)], 20U);
}

// AHRS samples (yaw rate and acceleration) older than the horizon have their own late counter.
TEST(NavHorizon, LateImuSamplesAreCountedAsLate) {
  NavFilter f(with_horizon(150.0), kPeriodS);
  Feeder feed;
  feed.run(f, 0.0, 3.0);
  const TimeNs now = ns(3.05);
  const TimeNs old = f.horizon_time_ns() - ns(0.001);
  const std::uint64_t before = f.counters().imu_rejected;
  EXPECT_FALSE(f.on_gyro(old, 0.0, now));
  EXPECT_FALSE(f.on_accel(old, Eigen::Vector3d::Zero(), now));
  EXPECT_EQ(f.counters().imu_rejected_late, 2U);
  EXPECT_EQ(f.counters().imu_rejected, before + 2U);
  // A future sample is rejected, but not as late.
  EXPECT_FALSE(f.on_gyro(now + ns(0.001), 0.0, now));
  EXPECT_EQ(f.counters().imu_rejected_late, 2U);
}

// The rings at the worst case the loader admits: the longest horizon at imu_max_rate_hz = 200
// and Ts = 50 ms (1210 ms), with every sensor at that rate. A ring holds a sample from its
// arrival until the horizon passes it, so the fullest rings come from sensors without latency:
// each then holds a whole horizon and a period. Nothing overflows, nothing is dropped, and every
// aid is fused.
TEST(NavHorizon, RingsHoldTheAdmittedWorstCase) {
  NavFilterConfig cfg;
  cfg.imu_max_rate_hz = 200.0;
  cfg.fusion_delay_ms = auv::firmware::max_fusion_delay_ms(cfg.imu_max_rate_hz, 50.0);
  ASSERT_DOUBLE_EQ(cfg.fusion_delay_ms, 1210.0);
  ASSERT_TRUE(auv::firmware::nav_config_error(cfg, kPeriodS).empty());
  ASSERT_LE(auv::firmware::nav_ring_samples(cfg.fusion_delay_ms, 200.0, kPeriodS),
            static_cast<double>(kNavRingCapacity));
  NavFilter f(cfg, kPeriodS);
  Feeder feed;
  feed.imu = Stream{200.0, 0.0};
  feed.depth = Stream{200.0, 0.0};
  feed.dvl = Stream{200.0, 0.0};
  feed.fix = Stream{200.0, 0.0};
  const NavOutput out = feed.run(f, 0.0, 10.0);
  ASSERT_TRUE(f.initialised());
  EXPECT_NE(out.health, NavHealth::kStale);
  EXPECT_EQ(all_overflow(f.counters()), 0U);
  EXPECT_EQ(all_late(f.counters()), 0U);
  EXPECT_GT(f.counters().fused[aid(NavAid::kDvl)], 1000U);
  EXPECT_GT(f.counters().fused[aid(NavAid::kDepth)], 1000U);
  EXPECT_LT(feed.max_pos_err, 0.01);
}

// The DVL's ping window (NavFilterConfig::dvl_window_ms): a sample is the mean velocity over
// [t - w/2, t + w/2], predicted as v(t) plus the mean change over the window.

NavFilterConfig with_dvl_window(double window_ms) {
  NavFilterConfig c = with_horizon(160.0);  // the shipped "auto" horizon: 60 + 100 / 2 + 50 ms
  c.dvl_window_ms = window_ms;
  return c;
}

// A known case: no rotation, no bias, the acceleration stepping from 0 to a at t. The velocity
// change is 0 before t and a tau after, so its mean over [t - w/2, t + w/2] is a w / 8 (the
// trapezoids are exact on it); a point sample (window 0) has none.
TEST(NavDvlWindow, OffsetOfAnAccelerationStepAtTheStampIsAWOver8) {
  NavFilter f(with_dvl_window(100.0), kPeriodS);
  NavFilter point(with_dvl_window(0.0), kPeriodS);
  const Eigen::Vector3d a(0.8, -0.4, 0.2);
  for (int k = 90; k <= 110; ++k) {  // 100 Hz, each sample the mean over the 10 ms before it
    const TimeNs t = ns(0.01 * k);
    const Eigen::Vector3d acc = k > 100 ? a : Eigen::Vector3d::Zero();
    for (NavFilter* g : {&f, &point}) {
      ASSERT_TRUE(g->on_gyro(t, 0.0, t));
      ASSERT_TRUE(g->on_accel(t, acc, t));
    }
  }
  const Eigen::Vector3d expected = a * (0.1 / 8.0);
  EXPECT_LT((f.dvl_window_offset(ns(1.0)) - expected).norm(), 1e-9)
      << f.dvl_window_offset(ns(1.0)).transpose() << " vs " << expected.transpose();
  // Half a window later the acceleration is a over all of [1.0, 1.1]: the velocity is a ramp
  // there, and a ramp's mean change about its centre is 0.
  EXPECT_LT(f.dvl_window_offset(ns(1.05)).norm(), 1e-9);
  EXPECT_EQ(point.dvl_window_offset(ns(1.0)), Eigen::Vector3d::Zero());
}

// The IMU ring keeps half a window before the horizon (trim_imu): a sample stamped just after
// the horizon needs the inputs up to w/2 before it. Alternating thrust, noise-free, a 165 ms
// horizon (at 4.835 s after the step at 5 s, off the 10 ms AHRS grid): the offset for a ping
// stamped at 4.84 s, whose window [4.79, 4.89] holds the reversal at 4.80 s, is the true mean
// over the window minus the velocity at 4.84 s (the trapezoids are exact on this grid).
TEST(NavDvlWindow, OffsetUsesTheInputsHalfAWindowBeforeTheHorizon) {
  NavFilterConfig cfg = with_dvl_window(100.0);
  cfg.fusion_delay_ms = 165.0;
  NavFilter f(cfg, kPeriodS);
  BasicFeeder<AlternatingSurge> feed;
  feed.dvl_window_s = 0.1;
  feed.run(f, 0.0, 5.0);
  ASSERT_TRUE(f.initialised());
  ASSERT_EQ(f.horizon_time_ns(), ns(4.835));
  const AlternatingSurge& m = feed.c;
  const double t = 4.84;
  const double expected = (m.x(t + 0.05) - m.x(t - 0.05)) / 0.1 - m.u(t);
  const Eigen::Vector3d off = f.dvl_window_offset(ns(t));
  EXPECT_NEAR(off.x(), expected, 1e-5);
  EXPECT_NEAR(off.y(), 0.0, 1e-5);
  EXPECT_NEAR(off.z(), 0.0, 1e-5);
}

/// A 20 s run of `Motion` without sensor noise: the DVL's samples as `dvl` delivers them, each
/// the true mean over a 100 ms ping (ping = true) or the point velocity (false), fused by a
/// filter with dvl_window_ms = window_ms.
template <class Motion>
BasicFeeder<Motion> ping_run(double window_ms, bool ping, Stream dvl, bool fix_on,
                             double score_from_s) {
  NavFilter f(with_dvl_window(window_ms), kPeriodS);
  BasicFeeder<Motion> feed;
  feed.dvl = dvl;
  feed.dvl_window_s = ping ? 0.1 : 0.0;
  feed.fix_on = fix_on;
  feed.score_from_s = score_from_s;
  feed.run(f, 0.0, 20.0);
  EXPECT_TRUE(f.initialised());
  EXPECT_GE(f.counters().fused[aid(NavAid::kDvl)], static_cast<std::uint32_t>(dvl.rate_hz * 18.0));
  return feed;
}

// Thrust reversing every 50 ms period (the high-gain laws' chatter) with the DVL's 100 ms pings
// in step with it (stamped at the reversals, 5 Hz, 100 ms late, noise-free, no fix): every
// ping's mean is amp w / 4 = 12.5 mm/s above the mid-ping velocity. Predicted as a window mean
// the filter follows the velocity to 0.1 mm/s and dead-reckons x as well as from point samples
// (the 12 mm both share is the start: x = 0 at the filter's start); taken as a point sample
// (dvl_window_ms = 0) the velocity is off by the offset and x drifts away.
TEST(NavDvlWindow, PingAveragedVelocityUnderAlternatingThrustIsPredicted) {
  const Stream dvl{5.0, 0.1};
  const auto ideal = ping_run<AlternatingSurge>(0.0, false, dvl, false, 2.0);  // point samples
  const auto windowed = ping_run<AlternatingSurge>(100.0, true, dvl, false, 2.0);
  const auto point = ping_run<AlternatingSurge>(0.0, true, dvl, false, 2.0);
  EXPECT_LT(windowed.max_vel_err, 0.0005);
  EXPECT_LT(windowed.max_pos_err, ideal.max_pos_err + 0.001)
      << "windowed " << windowed.max_pos_err << " m, point samples " << ideal.max_pos_err << " m";
  EXPECT_GT(point.max_vel_err, 0.01) << "point " << point.max_vel_err << " m/s";
  EXPECT_GT(point.max_pos_err, ideal.max_pos_err + 0.1)
      << "point " << point.max_pos_err << " m, point samples " << ideal.max_pos_err << " m";
}

// The 2 rad/s, 2 m/s circle (the paper's spiral; 3 Hz DVL and fix, 100 ms late, noise-free)
// with the pings as true 100 ms means: the mean lags the point velocity by 2 (1 - sinc(0.1)) =
// 3.3 mm/s, turning with it. With the window model the filter does as well as on point samples
// (after 10 s, past the start transient); taking the means as point samples doubles the velocity
// error and more than doubles the position error.
TEST(NavDvlWindow, PingAveragedVelocityOnTheCircleIsPredicted) {
  const Stream dvl{3.0, 0.1};
  const auto ideal = ping_run<Circle>(0.0, false, dvl, true, 10.0);
  const auto windowed = ping_run<Circle>(100.0, true, dvl, true, 10.0);
  const auto point = ping_run<Circle>(0.0, true, dvl, true, 10.0);
  EXPECT_LT(windowed.max_vel_err, 1.05 * ideal.max_vel_err + 1e-5)
      << "windowed " << windowed.max_vel_err << " m/s, point samples " << ideal.max_vel_err;
  EXPECT_LT(windowed.pos_rms(), 1.05 * ideal.pos_rms() + 1e-5)
      << "windowed " << windowed.pos_rms() << " m, point samples " << ideal.pos_rms();
  EXPECT_GT(point.max_vel_err, 1.6 * windowed.max_vel_err)
      << "point " << point.max_vel_err << " m/s, windowed " << windowed.max_vel_err;
  EXPECT_GT(point.pos_rms(), 2.0 * windowed.pos_rms())
      << "point " << point.pos_rms() << " m, windowed " << windowed.pos_rms();
}

// Through the whole firmware loop: a DVL whose frames are 490 ms old on arrival with the shipped
// 400 ms "auto" horizon (its config says at most 300 ms). The drops reach auv-fw's refusal summary
// per sensor, the end-of-run summary counts them, and a WARNING names the sensor, the count and
// the horizon. Nothing else is counted.
TEST(FusionDrops, ReachTheRefusalSummaryAndAWarning) {
  namespace proto = auv::proto;
  using auv::firmware::RejectCount;
  auv::firmware::test::LoopBench b(auv::firmware::test::shipped_config());
  const auto stamp = [](TimeNs t) {
    return static_cast<std::uint16_t>((t / 1'000'000) % proto::kSampleTimeModulo_ms);
  };
  std::uint64_t in_summaries = 0;
  for (int k = 0; k < 110; ++k) {
    const TimeNs now = b.now_ns();
    b.send(proto::Ahrs{true, stamp(now), 0.1, 0.0});
    b.send(proto::AhrsMotion{true, stamp(now), {0.0, 0.0, 0.0}});
    b.send(proto::PressureDepth{true, stamp(now), 1.0});
    b.send(proto::PositionFix{true, stamp(now), 0.0, 0.0});
    if (now >= ns(0.5)) {
      b.send(proto::DvlVelocity{true, stamp(now - ns(0.49)), 0.0, 0.0, 0.0});
    }
    b.send_heartbeat();
    ASSERT_TRUE(b.step());
    auv::firmware::LoopEvent e;
    while (b.loop().events().try_pop(e)) {
      if (e.kind == auv::firmware::LoopEventKind::kRejectSummary) {
        in_summaries += e.counts[static_cast<std::size_t>(RejectCount::kFusionTooOldDvl)];
        EXPECT_EQ(e.counts[static_cast<std::size_t>(RejectCount::kFusionTooOldPosition)], 0U);
        EXPECT_EQ(e.counts[static_cast<std::size_t>(RejectCount::kFusionTooOldAhrs)], 0U);
        EXPECT_EQ(e.counts[static_cast<std::size_t>(RejectCount::kFusionRingFull)], 0U);
        std::array<char, 512> line{};
        auv::firmware::format_event(e, line.data(), line.size());
        EXPECT_NE(std::string(line.data()).find(" fusion_too_old_dvl "), std::string::npos)
            << line.data();
      }
    }
  }
  const NavCounters& n = b.loop().front_end().nav_filter().counters();
  const std::uint64_t dropped = n.rejected_late[aid(NavAid::kDvl)];
  EXPECT_GE(dropped, 90U);
  EXPECT_EQ(n.fused[aid(NavAid::kDvl)], 0U);
  EXPECT_GT(in_summaries, 0U);
  EXPECT_LE(in_summaries, dropped);  // the last second's drops wait for the next summary
  EXPECT_NE(auv::firmware::fusion_summary_lines(b.loop()).find(
                "nav_dropped_too_old: dvl " + std::to_string(dropped) +
                " position 0 depth 0 ahrs 0 ring_full 0\n"),
            std::string::npos)
      << auv::firmware::fusion_summary_lines(b.loop());
  const std::string w = auv::firmware::fusion_warning_lines(b.loop());
  EXPECT_EQ(w.rfind("WARNING: navigation dropped " + std::to_string(dropped) +
                        " dvl samples older than its 400 ms fusion horizon on arrival",
                    0),
            0U)
      << w;
  EXPECT_EQ(std::count(w.begin(), w.end(), '\n'), 1);
}

// Nothing dropped, no WARNING.
TEST(FusionDrops, NoWarningWhenNothingIsDropped) {
  auv::firmware::test::LoopBench b(auv::firmware::test::shipped_config());
  for (int k = 0; k < 40; ++k) {
    b.send_sensors();
    b.send_heartbeat();
    ASSERT_TRUE(b.step());
  }
  ASSERT_TRUE(b.loop().front_end().nav_filter().initialised());
  EXPECT_EQ(auv::firmware::fusion_warning_lines(b.loop()), "");
}

}  // namespace
