#include "auv/firmware/nav_filter.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>

namespace {

using auv::firmware::kNavImuCapacity;
using auv::firmware::NavAid;
using auv::firmware::NavFilter;
using auv::firmware::NavFilterConfig;
using auv::firmware::NavHealth;
using auv::firmware::NavOutput;
using auv::firmware::TimeNs;

constexpr TimeNs kMs = 1'000'000;
constexpr double kPeriodS = 0.05;

std::size_t aid(NavAid a) {
  return static_cast<std::size_t>(a);
}

/// A vehicle on a circle of radius rho at angular rate omega with constant heading 0 (the
/// paper's spiral in the horizontal plane), plus a constant descent rate: exact kinematics.
struct Circle {
  double rho = 1.0;
  double omega = 2.0;
  double descent = 0.5;
  double x(double t) const { return rho * std::sin(omega * t); }
  double y(double t) const { return rho * std::cos(omega * t) - rho; }
  double z(double t) const { return descent * t; }
  double u(double t) const { return rho * omega * std::cos(omega * t); }  // heading 0: body = NED
  double v(double t) const { return -rho * omega * std::sin(omega * t); }
  double ax(double t) const { return -rho * omega * omega * std::sin(omega * t); }
  double ay(double t) const { return -rho * omega * omega * std::cos(omega * t); }
  /// Mean acceleration over (t - dt, t]: what an IMU's delta velocity gives.
  double ax_mean(double t, double dt) const { return (u(t) - u(t - dt)) / dt; }
  double ay_mean(double t, double dt) const { return (v(t) - v(t - dt)) / dt; }
};

/// Feeds the filter sensor streams of `c` for `seconds`: IMU at imu_hz, heading with it, depth at
/// 20 Hz, DVL and position at dvl_hz, each delivered latency_ms after its sample time; runs one
/// step per period and returns the last output. dvl_off_* : DVL and position absent in [on, off).
struct Feeder {
  Circle c{};
  double imu_hz = 100.0;
  double dvl_hz = 3.0;
  double dvl_latency_s = 0.06;
  double dvl_off_start_s = -1.0;
  double dvl_off_end_s = -1.0;
  bool send_accel = true;
  bool send_position = true;         ///< false: no position system (dead reckoning from the start)
  double position_offset_x_m = 0.0;  ///< added to every fix (a jump of the position system)
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  ///< accelerometer bias (turn-on)
  double accel_noise_m_s2 = 0.006;                       ///< per sample, times `noise`
  double accel_bias_walk_rt_s = 0.0;                     ///< bias random walk, m/s^2/sqrt(s)
  double noise = 0.0;  ///< scale of white noise on every sensor (1 = realistic)
  std::mt19937_64 rng{7};
  std::normal_distribution<double> g{0.0, 1.0};
  /// Called after every step with its time and output (tests' own statistics).
  std::function<void(double, const NavOutput&)> on_step;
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
      const TimeNs now = static_cast<TimeNs>(std::llround(now_s * 1e9));
      // IMU and heading: every sample in (prev - 5 ms, now - 5 ms] (5 ms latency).
      const double dt = 1.0 / imu_hz;
      // Sample n is at n / rate (an integer counter: no drift of a summed float step).
      for (auto n = static_cast<std::int64_t>(std::ceil((prev_s - 0.005) * imu_hz + 1e-9));
           static_cast<double>(n) / imu_hz <= now_s - 0.005 + 1e-9; ++n) {
        const double t = static_cast<double>(n) / imu_hz;
        const TimeNs ts = static_cast<TimeNs>(std::llround(t * 1e9));
        accel_bias.head<2>() +=
            accel_bias_walk_rt_s * std::sqrt(dt) * Eigen::Vector2d(g(rng), g(rng));
        f.on_gyro(ts, 0.002 * noise * g(rng), now);
        if (send_accel) {
          f.on_accel(ts,
                     Eigen::Vector3d(c.ax_mean(t, dt) + accel_noise_m_s2 * noise * g(rng),
                                     c.ay_mean(t, dt) + accel_noise_m_s2 * noise * g(rng), 0.0) +
                         accel_bias,
                     now);
        }
        f.on_heading(ts, 0.003 * noise * g(rng), now);
      }
      for (auto n = static_cast<std::int64_t>(std::ceil((prev_s - 0.01) * 20.0 + 1e-9));
           static_cast<double>(n) / 20.0 <= now_s - 0.01 + 1e-9; ++n) {
        const double t = static_cast<double>(n) / 20.0;
        f.on_depth(static_cast<TimeNs>(std::llround(t * 1e9)), c.z(t) + 0.005 * noise * g(rng),
                   now);
      }
      for (auto n = static_cast<std::int64_t>(std::ceil((prev_s - dvl_latency_s) * dvl_hz + 1e-9));
           static_cast<double>(n) / dvl_hz <= now_s - dvl_latency_s + 1e-9; ++n) {
        const double t = static_cast<double>(n) / dvl_hz;
        if (t < 0.0 || (t >= dvl_off_start_s && t < dvl_off_end_s)) {
          continue;
        }
        const TimeNs ts = static_cast<TimeNs>(std::llround(t * 1e9));
        f.on_dvl(ts,
                 Eigen::Vector3d(c.u(t) + 0.003 * noise * g(rng), c.v(t) + 0.003 * noise * g(rng),
                                 c.descent + 0.003 * noise * g(rng)),
                 now);
        if (send_position) {
          f.on_position(ts, c.x(t) + position_offset_x_m + 0.02 * noise * g(rng),
                        c.y(t) + 0.02 * noise * g(rng), now);
        }
      }
      out = f.step(now);
      if (on_step) {
        on_step(now_s, out);
      }
      if (f.initialised() && now_s > 1.0) {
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

// Noise-free sensors on a 2 m/s circle with a 3 Hz DVL 60 ms late: the current-time estimate
// follows the truth to millimetres, and the TDE's acceleration is the true mean acceleration.
TEST(NavFilter, TracksACircleFromDelayedSlowAiding) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  const NavOutput out = feed.run(f, 0.0, 10.0);
  ASSERT_TRUE(f.initialised());
  EXPECT_EQ(out.health, NavHealth::kOk);
  EXPECT_LT(feed.max_pos_err, 0.005);
  EXPECT_LT(feed.max_vel_err, 0.005);
  ASSERT_TRUE(out.estimate.has_body_acc);
  // Mean d xi2/dt over the last period with heading 0: du/dt = ax, dv/dt = ay (r = 0); the
  // newest 5 ms are extrapolated (AHRS latency), 8 m/s^3 x 5 ms at most.
  const double t = 10.0;
  EXPECT_NEAR(out.estimate.body_acc(0), (feed.c.u(t) - feed.c.u(t - kPeriodS)) / kPeriodS, 0.05);
  EXPECT_NEAR(out.estimate.body_acc(1), (feed.c.v(t) - feed.c.v(t - kPeriodS)) / kPeriodS, 0.05);
  EXPECT_GT(f.counters().fused[aid(NavAid::kDvl)], 25U);
  EXPECT_EQ(f.counters().rejected_gate[aid(NavAid::kDvl)], 0U);
}

// Realistic noise: estimation errors at the bounds (2 cm, 2 cm/s) with margin, and the
// position covariance is consistent with the error it reports.
TEST(NavFilter, RealisticNoiseStaysWithinCentimetres) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.noise = 1.0;
  const NavOutput out = feed.run(f, 0.0, 30.0);
  EXPECT_LT(feed.pos_rms(), 0.01);
  EXPECT_LT(feed.max_vel_err, 0.02);
  EXPECT_GT(out.position_sigma_m, 0.001);
  EXPECT_LT(out.position_sigma_m, 0.02);
  EXPECT_EQ(out.health, NavHealth::kOk);
}

// Without DVL and position for 10 s the filter dead-reckons on the accelerometer: health goes
// degraded (no velocity aiding), the drift stays bounded, and the aiding's return restores ok.
TEST(NavFilter, DvlDropoutDegradesThenRecovers) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.noise = 1.0;
  feed.dvl_off_start_s = 10.0;
  feed.dvl_off_end_s = 20.0;
  feed.run(f, 0.0, 10.0);
  const NavOutput during = feed.run(f, 10.0, 19.9);
  EXPECT_EQ(during.health, NavHealth::kDegraded);
  EXPECT_LT(feed.max_pos_err, 0.25) << "dead-reckoning drift over 10 s";
  const NavOutput after = feed.run(f, 19.9, 25.0);
  EXPECT_EQ(after.health, NavHealth::kOk);
}

// With the position uncertainty above position_stale_m the filter says stale (failsafe).
TEST(NavFilter, LongDropoutGoesStale) {
  NavFilterConfig cfg;
  cfg.accel_noise_m_s2_rt_hz = 0.05;  // a poor accelerometer: the covariance grows fast
  NavFilter f(cfg, kPeriodS);
  Feeder feed;
  feed.dvl_off_start_s = 5.0;
  feed.dvl_off_end_s = 1000.0;
  feed.run(f, 0.0, 5.0);
  const NavOutput out = feed.run(f, 5.0, 60.0);
  EXPECT_EQ(out.health, NavHealth::kStale);
  EXPECT_GT(out.position_sigma_m, cfg.position_stale_m);
}

// A DVL sample far from the state is gated out and counted; a persistent jump is accepted by a
// reset after gate_reset_ms.
TEST(NavFilter, InnovationGateRejectsAnOutlierAndResetsOnAPersistentJump) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.run(f, 0.0, 5.0);
  const TimeNs now = static_cast<TimeNs>(5.05e9);
  ASSERT_TRUE(f.on_dvl(static_cast<TimeNs>(5.0e9), Eigen::Vector3d(3.0, 0.0, 0.0), now));
  f.step(now);
  f.step(now + 4 * kMs * 50);
  EXPECT_EQ(f.counters().rejected_gate[aid(NavAid::kDvl)], 1U);
  // A position that stays 2 m away for longer than gate_reset_ms is taken over.
  NavFilter g(NavFilterConfig{}, kPeriodS);
  Feeder feed2;
  feed2.run(g, 0.0, 2.0);
  for (int k = 1; k <= 80; ++k) {
    const TimeNs t = static_cast<TimeNs>((2.0 + 0.05 * static_cast<double>(k)) * 1e9);
    g.on_position(t - 60 * kMs, 5.0, 5.0, t);
    g.step(t);
  }
  EXPECT_GE(g.counters().resets[aid(NavAid::kPosition)], 1U);
  EXPECT_NEAR(g.horizon_state()(auv::firmware::kNavX), 5.0, 0.5);
}

// Time rules: a sample stamped after now is refused; one older than the horizon (its latency
// exceeds fusion_delay_ms) is refused; a repeated time is refused. Each has its own counter.
TEST(NavFilter, FutureLateAndRepeatedSamplesAreCounted) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.run(f, 0.0, 2.0);
  const TimeNs now = static_cast<TimeNs>(2.05e9);
  EXPECT_FALSE(f.on_depth(now + kMs, 1.0, now));
  EXPECT_EQ(f.counters().rejected_future[aid(NavAid::kDepth)], 1U);
  EXPECT_FALSE(f.on_depth(f.horizon_time_ns() - kMs, 1.0, now));
  EXPECT_EQ(f.counters().rejected_late[aid(NavAid::kDepth)], 1U);
  EXPECT_TRUE(f.on_depth(now - 5 * kMs, 1.0, now));
  EXPECT_FALSE(f.on_depth(now - 5 * kMs, 1.0, now));
  EXPECT_EQ(f.counters().rejected_order[aid(NavAid::kDepth)], 1U);
  EXPECT_FALSE(f.on_dvl(now - 5 * kMs,
                        Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0), now));
  EXPECT_FALSE(f.on_dvl(now - 5 * kMs, Eigen::Vector3d(1e300, 0.0, 0.0), now));
  EXPECT_EQ(f.counters().rejected_invalid[aid(NavAid::kDvl)], 2U);
  EXPECT_FALSE(f.on_accel(now + kMs, Eigen::Vector3d::Zero(), now));
  EXPECT_GE(f.counters().imu_rejected, 1U);
}

// Without AhrsMotion the filter still runs (constant-velocity prediction) but says degraded.
// accel_missing_noise must suit the vehicle's accelerations: with the default 0.5 m/s^2/rt(Hz)
// the velocity uncertainty between 3 Hz DVL samples exceeds velocity_stale_m_s (stale).
TEST(NavFilter, WithoutAccelerationItIsDegraded) {
  NavFilterConfig cfg;
  cfg.accel_missing_noise_m_s2_rt_hz = 0.1;
  NavFilter f(cfg, kPeriodS);
  Feeder feed;
  feed.send_accel = false;
  feed.c.omega = 0.2;  // a slow circle the constant-velocity model can follow
  const NavOutput out = feed.run(f, 0.0, 10.0);
  EXPECT_EQ(out.health, NavHealth::kDegraded);
  EXPECT_LT(feed.pos_rms(), 0.05);
}

// Before heading, depth and a position fix have arrived the filter reports missing and zeros.
TEST(NavFilter, MissingUntilInitialised) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  const NavOutput out = f.step(static_cast<TimeNs>(1e9));
  EXPECT_EQ(out.health, NavHealth::kMissing);
  EXPECT_FALSE(f.initialised());
  EXPECT_TRUE(out.estimate.pose.isZero());
}

// A flood of IMU samples beyond the ring's capacity is counted, never written past the buffer.
TEST(NavFilter, ImuOverflowIsCounted) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  const TimeNs now = static_cast<TimeNs>(10e9);
  for (std::size_t i = 0; i < kNavImuCapacity + 10; ++i) {
    f.on_gyro(static_cast<TimeNs>(9e9) + static_cast<TimeNs>(i) * 1000, 0.0, now);
  }
  EXPECT_EQ(f.counters().imu_overflow, 10U);
  // step() trims it back: the buffer accepts new samples afterwards.
  f.step(now);
  EXPECT_TRUE(f.on_gyro(now, 0.0, now));
}

// The buffer bound: a fusion delay and IMU rate that need more samples than the fixed rings
// hold are refused with the key that limits: the rate only when it would not fit without a
// horizon, else the horizon.
TEST(NavFilter, ConfigBoundsTheBuffers) {
  NavFilterConfig c;
  EXPECT_TRUE(auv::firmware::nav_config_error(c, kPeriodS).empty());
  c.fusion_delay_ms = 450.0;  // a 300 ms DVL with its ping and a period, at 200 Hz
  EXPECT_TRUE(auv::firmware::nav_config_error(c, kPeriodS).empty());
  c.fusion_delay_ms = 1300.0;
  EXPECT_EQ(auv::firmware::nav_config_error(c, kPeriodS), "fusion_delay_ms");
  c = NavFilterConfig{};
  c.imu_max_rate_hz = 2000.0;
  EXPECT_EQ(auv::firmware::nav_config_error(c, kPeriodS), "fusion_delay_ms");
  c.imu_max_rate_hz = 2000.0;
  EXPECT_EQ(auv::firmware::nav_config_error(c, 0.2), "imu_max_rate_hz");
  c = NavFilterConfig{};
  c.position_stale_m = c.position_degraded_m;
  EXPECT_EQ(auv::firmware::nav_config_error(c, kPeriodS), "position_stale_m");
}

}  // namespace

namespace nav_without_fix {

using auv::firmware::kNavX;

// No position system: the filter starts at x, y = 0 (the nav frame's origin is the start
// position; the circle starts there), its health is dead_reckoning (usable), and it tracks the
// circle from the DVL and the accelerometer.
TEST(NavFilterWithoutFix, StartsAtTheOriginAndDeadReckons) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.send_position = false;
  feed.noise = 1.0;
  const NavOutput early = feed.run(f, 0.0, 2.0);
  ASSERT_TRUE(f.initialised());
  EXPECT_EQ(f.counters().started_without_fix, 1U);
  EXPECT_EQ(early.health, NavHealth::kDeadReckoning);
  EXPECT_FALSE(early.absolute_position);
  const NavOutput late = feed.run(f, 2.0, 30.0);
  EXPECT_EQ(late.health, NavHealth::kDeadReckoning);
  EXPECT_LT(feed.max_pos_err, 0.05);
  EXPECT_GT(late.position_sigma_m, early.position_sigma_m);  // grows without a fix
}

// A fix that jumps 10 cm (after 10 s of dead reckoning, the position system is 10 cm off the
// start): the horizon takes it within a few fixes, but the output moves to it smoothly, never by
// more than 1 cm in a period (without the blend: 5 cm at once).
TEST(NavFilterWithoutFix, FixJumpReachesTheOutputWithoutAStep) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.send_position = false;
  feed.run(f, 0.0, 10.0);
  feed.send_position = true;
  feed.position_offset_x_m = 0.10;
  double prev_err = 0.0;
  double max_step = 0.0;
  bool first = true;
  feed.on_step = [&](double t, const NavOutput& out) {
    const double err = out.estimate.pose(0) - feed.c.x(t);
    if (!first) {
      max_step = std::max(max_step, std::abs(err - prev_err));
    }
    first = false;
    prev_err = err;
  };
  const NavOutput out = feed.run(f, 10.0, 15.0);
  EXPECT_NEAR(f.horizon_state()(kNavX) - feed.c.x(static_cast<double>(f.horizon_time_ns()) * 1e-9),
              0.10, 0.01);
  EXPECT_LT(max_step, 0.01);
  EXPECT_NEAR(prev_err, 0.10, 0.015);
  EXPECT_TRUE(out.absolute_position);
  EXPECT_EQ(out.health, NavHealth::kOk);
  // The same jump without the blend is one step of about 10 cm.
  NavFilterConfig raw;
  raw.fix_blend_time_s = 0.0;
  NavFilter g(raw, kPeriodS);
  Feeder feed2;
  feed2.send_position = false;
  feed2.run(g, 0.0, 10.0);
  feed2.send_position = true;
  feed2.position_offset_x_m = 0.10;
  first = true;
  max_step = 0.0;
  feed2.on_step = [&](double t, const NavOutput& o) {
    const double err = o.estimate.pose(0) - feed2.c.x(t);
    if (!first) {
      max_step = std::max(max_step, std::abs(err - prev_err));
    }
    first = false;
    prev_err = err;
  };
  feed2.run(g, 10.0, 15.0);
  EXPECT_GT(max_step, 0.03);  // the first fused fix moves the output by half the jump at once
}

// Covariance consistency over a dead-reckoning interval: no fix, the DVL lost for 20 s, an
// accelerometer with the noise density, turn-on bias and bias walk the config models (1e-3
// m/s^2/sqrt(Hz): 0.01 per sample at 100 Hz; 3 mm/s^2; 1e-4 m/s^2/sqrt(s)). Over 8 noise seeds,
// the mean horizontal NEES (2 dof) stays near 2 and the error inside 3 sigma on most steps.
TEST(NavFilterWithoutFix, DeadReckoningCovarianceIsConsistent) {
  double nees_sum = 0.0;
  int n = 0;
  int inside = 0;
  NavFilterConfig cfg;
  cfg.init_position_m = 0.001;  // the feed starts exactly at the origin
  for (int seed = 1; seed <= 8; ++seed) {
    NavFilter f(cfg, kPeriodS);
    Feeder feed;
    feed.rng.seed(static_cast<std::uint64_t>(seed));
    feed.send_position = false;
    feed.noise = 1.0;
    feed.accel_bias = Eigen::Vector3d(0.003 * feed.g(feed.rng), 0.003 * feed.g(feed.rng), 0.0);
    feed.accel_noise_m_s2 = 0.01;
    feed.accel_bias_walk_rt_s = 1e-4;
    feed.dvl_off_start_s = 10.0;
    feed.dvl_off_end_s = 30.0;
    feed.on_step = [&](double t, const NavOutput& out) {
      if (t < 10.5 || t > 30.0) {
        return;
      }
      const Eigen::Vector2d e(out.estimate.pose(0) - feed.c.x(t),
                              out.estimate.pose(1) - feed.c.y(t));
      const Eigen::Matrix2d p = out.covariance.topLeftCorner<2, 2>();
      const double nees = e.dot(p.inverse() * e);
      nees_sum += nees;
      ++n;
      inside += nees <= 11.83 ? 1 : 0;  // chi-square, 2 dof, p = 0.9973 (3 sigma)
    };
    feed.run(f, 0.0, 30.0);
  }
  ASSERT_GT(n, 0);
  const double mean = nees_sum / static_cast<double>(n);
  EXPECT_GT(mean, 0.5);
  EXPECT_LT(mean, 4.0);
  EXPECT_GE(static_cast<double>(inside) / static_cast<double>(n), 0.9);
}

}  // namespace nav_without_fix
