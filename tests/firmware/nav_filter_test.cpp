#include "auv/firmware/estimation/nav_filter.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>

#include "auv/firmware/report/loop_events.hpp"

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
  /// Attacks from attack_from_s on (time since then: tau): DVL bias + rate * tau (m/s), depth
  /// + depth_drift_m_s * tau, accelerometer bias (x) attack_accel_m_s2 until attack_to_s.
  double attack_from_s = 1e9;
  double attack_to_s = 1e9;
  Eigen::Vector3d dvl_bias_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d dvl_bias_rate_m_s2 = Eigen::Vector3d::Zero();
  double depth_drift_m_s = 0.0;
  double attack_accel_m_s2 = 0.0;
  double position_step_x_m = 0.0;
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
          const double attack = t >= attack_from_s && t < attack_to_s ? attack_accel_m_s2 : 0.0;
          f.on_accel(ts,
                     Eigen::Vector3d(c.ax_mean(t, dt) + accel_noise_m_s2 * noise * g(rng) + attack,
                                     c.ay_mean(t, dt) + accel_noise_m_s2 * noise * g(rng), 0.0) +
                         accel_bias,
                     now);
        }
        f.on_heading(ts, 0.003 * noise * g(rng), now);
      }
      for (auto n = static_cast<std::int64_t>(std::ceil((prev_s - 0.01) * 20.0 + 1e-9));
           static_cast<double>(n) / 20.0 <= now_s - 0.01 + 1e-9; ++n) {
        const double t = static_cast<double>(n) / 20.0;
        const double drift = t >= attack_from_s ? depth_drift_m_s * (t - attack_from_s) : 0.0;
        f.on_depth(static_cast<TimeNs>(std::llround(t * 1e9)),
                   c.z(t) + drift + 0.005 * noise * g(rng), now);
      }
      for (auto n = static_cast<std::int64_t>(std::ceil((prev_s - dvl_latency_s) * dvl_hz + 1e-9));
           static_cast<double>(n) / dvl_hz <= now_s - dvl_latency_s + 1e-9; ++n) {
        const double t = static_cast<double>(n) / dvl_hz;
        if (t < 0.0 || (t >= dvl_off_start_s && t < dvl_off_end_s)) {
          continue;
        }
        const TimeNs ts = static_cast<TimeNs>(std::llround(t * 1e9));
        const Eigen::Vector3d bias =
            t >= attack_from_s
                ? Eigen::Vector3d(dvl_bias_m_s + dvl_bias_rate_m_s2 * (t - attack_from_s))
                : Eigen::Vector3d::Zero();
        f.on_dvl(ts,
                 Eigen::Vector3d(c.u(t) + 0.003 * noise * g(rng), c.v(t) + 0.003 * noise * g(rng),
                                 c.descent + 0.003 * noise * g(rng)) +
                     bias,
                 now);
        if (send_position) {
          const double step_x = t >= attack_from_s ? position_step_x_m : 0.0;
          f.on_position(ts, c.x(t) + position_offset_x_m + step_x + 0.02 * noise * g(rng),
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

// A DVL sample far from the state is gated out and counted; a position that stays away is
// marked inconsistent (here by the drift test, before gate_reset_ms), not taken over.
TEST(NavFilter, InnovationGateRejectsAnOutlierAndMarksAPersistentJump) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.run(f, 0.0, 5.0);
  const TimeNs now = static_cast<TimeNs>(5.05e9);
  ASSERT_TRUE(f.on_dvl(static_cast<TimeNs>(5.0e9), Eigen::Vector3d(3.0, 0.0, 0.0), now));
  f.step(now);
  f.step(now + 4 * kMs * 50);
  EXPECT_EQ(f.counters().rejected_gate[aid(NavAid::kDvl)], 1U);
  EXPECT_EQ(f.aid_state(NavAid::kDvl), auv::firmware::NavAidState::kOk);
  NavFilter g(NavFilterConfig{}, kPeriodS);
  Feeder feed2;
  feed2.run(g, 0.0, 2.0);
  for (int k = 1; k <= 80; ++k) {
    const TimeNs t = static_cast<TimeNs>((2.0 + 0.05 * static_cast<double>(k)) * 1e9);
    g.on_position(t - 60 * kMs, 5.0, 5.0, t);
    g.step(t);
  }
  EXPECT_EQ(g.counters().step_alarms[aid(NavAid::kPosition)] +
                g.counters().drift_alarms[aid(NavAid::kPosition)],
            1U);
  EXPECT_EQ(g.aid_state(NavAid::kPosition), auv::firmware::NavAidState::kInconsistent);
  EXPECT_GT(g.counters().rejected_inconsistent[aid(NavAid::kPosition)], 0U);
  EXPECT_GT(std::abs(g.horizon_state()(auv::firmware::kNavX) - 5.0), 2.0) << "not taken over";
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

namespace nav_integrity {

using auv::firmware::NavAidState;
using auv::firmware::NavStateMat;

/// Finite, and positive semi-definite up to rounding (smallest eigenvalue >= -1e-9 of the
/// largest magnitude).
template <int N>
bool psd(const Eigen::Matrix<double, N, N>& p) {
  if (!p.allFinite()) {
    return false;
  }
  using Mat = Eigen::Matrix<double, N, N>;
  const Mat sym = 0.5 * (p + p.transpose());
  const Eigen::SelfAdjointEigenSolver<Mat> es(sym);
  const Eigen::Matrix<double, N, 1>& ev = es.eigenvalues();
  return ev.minCoeff() >= -1e-9 * std::max(ev.cwiseAbs().maxCoeff(), 1e-300);
}

/// What a usable output must be: finite pose, velocity and sigmas, PSD covariances.
bool sound(const NavFilter& f, const NavOutput& out) {
  return out.estimate.pose.allFinite() && out.estimate.body_vel.allFinite() &&
         std::isfinite(out.position_sigma_m) && std::isfinite(out.velocity_sigma_m_s) &&
         psd(f.horizon_covariance()) && psd(out.covariance);
}

TimeNs ns(double t_s) {
  return static_cast<TimeNs>(std::llround(t_s * 1e9));
}

// The reproducer of docs/firmware.md, "Numerics: a filter that cannot lie": a burst of 116 AHRS
// samples ramping the yaw rate to 16 rad/s, then steps 1028 ms apart with one AHRS sample each. The
// covariance was propagated over the whole interval with F = I + A dt (P x270 per step to 1e15,
// then negative variances and NaN) while the health said degraded, because `sigma > limit` is false
// for NaN. Now no step may report a usable health with a covariance that is not finite and PSD, and
// the filter never resets.
TEST(NavFilterIntegrity, LongIntervalsAtSixteenRadPerSecondNeverGiveAUsableLie) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.noise = 1.0;
  feed.run(f, 0.0, 5.0);
  ASSERT_EQ(f.step(ns(5.0)).health, NavHealth::kOk);
  TimeNs now = ns(5.05);
  double psi = 0.0;
  double t_prev = 4.995;
  for (int k = 1; k <= 116; ++k) {
    const double t = 4.995 + 0.05 * static_cast<double>(k) / 116.0;
    const double r = 16.0 * static_cast<double>(k) / 116.0;
    psi += r * (t - t_prev);
    t_prev = t;
    f.on_gyro(ns(t), r, now);
    f.on_accel(ns(t), Eigen::Vector3d::Zero(), now);
    f.on_heading(ns(t), std::remainder(psi, 2.0 * std::numbers::pi), now);
  }
  int usable_steps = 0;
  for (int k = 0; k < 200; ++k) {
    const NavOutput out = f.step(now);
    if (auv::firmware::usable(out.health)) {
      ++usable_steps;
      ASSERT_TRUE(sound(f, out)) << "step " << k << ": health " << to_string(out.health)
                                 << ", position sigma " << out.position_sigma_m;
    }
    ASSERT_TRUE(psd(f.horizon_covariance())) << "step " << k;
    now += 1028 * kMs;
    const double t = static_cast<double>(now) * 1e-9 - 0.005;
    psi += 16.0 * 1.028;
    f.on_gyro(ns(t), 16.0, now);
    f.on_accel(ns(t), Eigen::Vector3d::Zero(), now);
    f.on_heading(ns(t), std::remainder(psi, 2.0 * std::numbers::pi), now);
  }
  EXPECT_EQ(f.counters().numeric_resets, 0U);
  EXPECT_GT(usable_steps, 0);  // the check above did run
}

// A non-finite state (a yaw rate of 1e300 reaches the filter directly; the front-end's envelope
// refuses it on the vehicle) resets the filter: health fault, counted, until it has
// re-initialised from fresh samples.
TEST(NavFilterIntegrity, NonFiniteStateResetsTheFilterAndSaysFault) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.run(f, 0.0, 5.0);
  const TimeNs now = ns(5.05);
  ASSERT_TRUE(f.on_gyro(ns(5.0), 1e300, now));
  const NavOutput out = f.step(now);
  EXPECT_EQ(out.health, NavHealth::kFault);
  EXPECT_FALSE(auv::firmware::usable(out.health));
  EXPECT_EQ(f.counters().numeric_resets, 1U);
  EXPECT_FALSE(f.initialised());
  EXPECT_EQ(f.step(ns(5.1)).health, NavHealth::kFault);
  const NavOutput later = feed.run(f, 5.1, 8.0);
  EXPECT_TRUE(f.initialised());
  EXPECT_EQ(later.health, NavHealth::kOk);
  EXPECT_EQ(f.counters().numeric_resets, 1U);
}

/// The alarms of every aid (step + drift).
std::uint64_t alarms(const NavFilter& f) {
  std::uint64_t n = 0;
  for (std::size_t a = 0; a < auv::firmware::kNavAidCount; ++a) {
    n += f.counters().step_alarms[a] + f.counters().drift_alarms[a];
  }
  return n;
}

// Clean runs raise no consistency alarm: realistic noise, with and without a fix, a turn-on
// accelerometer bias and its walk, a 10 s DVL dropout, over 6 seeds of 60 s.
TEST(NavFilterConsistency, CleanRunsRaiseNoAlarm) {
  for (int seed = 1; seed <= 6; ++seed) {
    for (const bool fix : {true, false}) {
      NavFilter f(NavFilterConfig{}, kPeriodS);
      Feeder feed;
      feed.rng.seed(static_cast<std::uint64_t>(seed));
      feed.noise = 1.0;
      feed.send_position = fix;
      feed.accel_bias = Eigen::Vector3d(0.003 * feed.g(feed.rng), 0.003 * feed.g(feed.rng), 0.0);
      feed.accel_noise_m_s2 = 0.01;
      feed.accel_bias_walk_rt_s = 1e-4;
      feed.dvl_off_start_s = 30.0;
      feed.dvl_off_end_s = 40.0;
      feed.run(f, 0.0, 60.0);
      EXPECT_EQ(alarms(f), 0U) << "seed " << seed << (fix ? " with" : " without") << " a fix";
      EXPECT_EQ(f.counters().numeric_resets, 0U);
    }
  }
}

/// Runs `feed` clean to 10 s, then under its attack (attack_from_s = 10) to `to_s`; returns the
/// output at the end.
NavOutput attacked(NavFilter& f, Feeder& feed, double to_s) {
  feed.noise = 1.0;
  feed.attack_from_s = 10.0;
  feed.run(f, 0.0, 10.0);
  EXPECT_EQ(alarms(f), 0U) << "before the attack";
  return feed.run(f, 10.0, to_s);
}

// A +3 m step of the position fix (inside the front-end's 5 m margin): the step test marks the
// fix after gate_reset_ms instead of taking it over; x, y dead-reckon on, within centimetres.
TEST(NavFilterConsistency, PositionStepIsMarkedNotTakenOver) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.position_step_x_m = 3.0;
  const NavOutput out = attacked(f, feed, 20.0);
  EXPECT_EQ(f.aid_state(NavAid::kPosition), NavAidState::kInconsistent);
  EXPECT_EQ(f.counters().step_alarms[aid(NavAid::kPosition)], 1U);
  EXPECT_EQ(out.aid_state[aid(NavAid::kPosition)], NavAidState::kInconsistent);
  EXPECT_EQ(out.health, NavHealth::kDeadReckoning);
  EXPECT_LT(feed.max_pos_err, 0.05);
}

// A DVL biased by +0.5 m/s: marked within gate_reset_ms plus one DVL period; the health is
// stale (the failsafe), and the estimate had not followed the bias meanwhile.
TEST(NavFilterConsistency, DvlBiasIsMarkedAndFailsTheHealth) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.dvl_bias_m_s = Eigen::Vector3d(0.5, 0.0, 0.0);
  const NavOutput out = attacked(f, feed, 12.6);
  EXPECT_EQ(f.aid_state(NavAid::kDvl), NavAidState::kInconsistent);
  EXPECT_EQ(out.health, NavHealth::kStale);
  EXPECT_LT(feed.max_pos_err, 0.1);
}

// An accelerometer biased by +0.5 m/s^2 for 5 s: the DVL's innovation (DVL against the
// integrated acceleration) fails within the 5 s; the check cannot tell which of the two is
// wrong, so it marks the velocity aid and the health goes stale (the failsafe).
TEST(NavFilterConsistency, AccelerometerBiasFailsTheDvlCrossCheck) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.attack_accel_m_s2 = 0.5;
  feed.attack_to_s = 15.0;
  const NavOutput out = attacked(f, feed, 15.0);
  EXPECT_EQ(f.aid_state(NavAid::kDvl), NavAidState::kInconsistent);
  EXPECT_EQ(out.health, NavHealth::kStale);
}

// AhrsMotion at 19.9 m/s^2 (inside the 20 m/s^2 envelope) for 10 samples: the velocity is 2 m/s
// off, every DVL sample after it is a gross error, and the second marks the DVL (the step
// test's fast path, gate_gross_factor) within a second, not after gate_reset_ms.
TEST(NavFilterConsistency, ForgedAccelerationBurstIsCaughtByTheNextDvlSamples) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.attack_accel_m_s2 = 19.9;
  feed.attack_to_s = 10.1;
  const NavOutput out = attacked(f, feed, 11.0);
  EXPECT_EQ(f.aid_state(NavAid::kDvl), NavAidState::kInconsistent);
  EXPECT_EQ(f.counters().step_alarms[aid(NavAid::kDvl)], 1U);
  EXPECT_EQ(out.health, NavHealth::kStale);
}

// A single gross DVL outlier is not an alarm (two in a row are).
TEST(NavFilterConsistency, OneGrossOutlierIsNotAnAlarm) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.noise = 1.0;
  feed.run(f, 0.0, 10.0);
  const TimeNs now = ns(10.0) + 10 * kMs;
  ASSERT_TRUE(f.on_dvl(ns(10.0) - 50 * kMs, Eigen::Vector3d(3.0, 0.0, 0.0), now));
  feed.run(f, 10.0, 20.0);
  EXPECT_EQ(alarms(f), 0U);
  EXPECT_EQ(f.step(ns(20.0)).health, NavHealth::kOk);
}

// The loop's log lines for a marked aid and a numeric reset (VehicleCore emits them on the step
// the filter's state changes).
TEST(NavFilterConsistency, FaultEventsHaveTheirLogLines) {
  auv::firmware::LoopEvent e;
  e.kind = auv::firmware::LoopEventKind::kNavFault;
  e.time_ns = 12'500'000'000;
  e.nav_aid = static_cast<std::uint8_t>(NavAid::kDvl);
  e.value = 2.25;
  char line[256];
  (void)auv::firmware::format_event(e, line, sizeof line);
  EXPECT_STREQ(line,
               "auv-fw: t=12.500 s navigation: dvl marked inconsistent by the step test (drift "
               "statistic 2.2): no longer fused");
  e.nav_aid = auv::firmware::kNavFaultNumeric;
  (void)auv::firmware::format_event(e, line, sizeof line);
  EXPECT_STREQ(line,
               "auv-fw: t=12.500 s navigation: non-finite or non-PSD state/covariance: filter "
               "reset (fault until it re-initialises)");
}

// Depth drifting at 5 cm/s against the DVL's heave velocity: marked (by the drift or the step
// test) within 10 s, the health stale.
TEST(NavFilterConsistency, DepthDriftFailsTheHeaveCrossCheck) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.depth_drift_m_s = 0.05;
  const NavOutput out = attacked(f, feed, 20.0);
  EXPECT_TRUE(f.aid_state(NavAid::kDepth) == NavAidState::kInconsistent ||
              f.aid_state(NavAid::kDvl) == NavAidState::kInconsistent);
  EXPECT_EQ(out.health, NavHealth::kStale);
}

}  // namespace nav_integrity

namespace nav_drift_bound {

using nav_integrity::alarms;

enum class Ramp { kDvl, kDepth, kPosition, kAccel };

struct RampResult {
  bool detected = false;
  double detect_after_s = -1.0;  ///< from the onset
  /// The output's error in the drifting quantity (horizontal position; z for the depth) when
  /// the alarm came, or at the end of the window when none came: what the drift cost.
  double err_m = 0.0;
};

/// A ramp of `slope` (DVL bias m/s^2 on u, depth m/s, fix m/s on x, accelerometer bias step
/// m/s^2 on x) from 10 s on, watched for `window_s`, seed 1, realistic noise.
RampResult run_ramp(Ramp kind, double slope, double window_s) {
  NavFilter f(NavFilterConfig{}, kPeriodS);
  Feeder feed;
  feed.noise = 1.0;
  feed.attack_from_s = 10.0;
  switch (kind) {
    case Ramp::kDvl:
      feed.dvl_bias_rate_m_s2 = Eigen::Vector3d(slope, 0.0, 0.0);
      break;
    case Ramp::kDepth:
      feed.depth_drift_m_s = slope;
      break;
    case Ramp::kPosition:
      break;
    case Ramp::kAccel:
      feed.attack_accel_m_s2 = slope;
      break;
  }
  RampResult r;
  feed.on_step = [&](double t, const NavOutput& out) {
    if (kind == Ramp::kPosition && t >= 10.0) {
      feed.position_offset_x_m = slope * (t - 10.0);
    }
    if (r.detected) {
      return;
    }
    r.err_m = kind == Ramp::kDepth ? std::abs(out.estimate.pose(2) - feed.c.z(t))
                                   : std::hypot(out.estimate.pose(0) - feed.c.x(t),
                                                out.estimate.pose(1) - feed.c.y(t));
    if (alarms(f) > 0) {
      r.detected = true;
      r.detect_after_s = t - 10.0;
    }
  };
  feed.run(f, 0.0, 10.0 + window_s);
  return r;
}

/// The smallest slope of a doubling sequence from `lo` that is detected within window_s.
double smallest_detected(Ramp kind, double lo, double hi, double window_s, const char* name,
                         const char* unit) {
  for (int k = 0;; ++k) {
    const double s = std::ldexp(lo, k);  // lo * 2^k, exactly as repeated doubling
    if (!(s <= hi * 1.0001)) {
      break;
    }
    const RampResult r = run_ramp(kind, s, window_s);
    std::printf("  %-9s slope %9.5f %-6s detected %-3s after %6.2f s  error then %.3f m\n", name, s,
                unit, r.detected ? "yes" : "no", r.detect_after_s, r.err_m);
    if (r.detected) {
      return s;
    }
  }
  return std::numeric_limits<double>::infinity();
}

// The drift bound (docs/firmware.md, "Consistency"): ramps of doubling slope from 10 s on, each
// watched for 60 s; prints every run and pins the smallest detected slope of each sensor. Run
// alone: auv_firmware_unit_tests --gtest_filter='NavDriftBound.*'
TEST(NavDriftBound, SmallestDetectedRampPerSensor) {
  constexpr double kWindowS = 60.0;
  const double dvl = smallest_detected(Ramp::kDvl, 1e-4, 1.0, kWindowS, "dvl", "m/s^2");
  const double depth = smallest_detected(Ramp::kDepth, 1e-4, 1.0, kWindowS, "depth", "m/s");
  const double fix = smallest_detected(Ramp::kPosition, 1e-4, 1.0, kWindowS, "position", "m/s");
  const double accel = smallest_detected(Ramp::kAccel, 1e-3, 1.0, kWindowS, "accel", "m/s^2");
  std::printf(
      "smallest detected within %.0f s: dvl %g m/s^2, depth %g m/s, position %g m/s, "
      "accel step %g m/s^2\n",
      kWindowS, dvl, depth, fix, accel);
  // The documented bounds (docs/firmware.md), pinned: detection must not get worse.
  EXPECT_LE(dvl, 2e-4 * 1.0001);
  EXPECT_LE(depth, 0.0128 * 1.0001);
  EXPECT_LE(fix, 0.0064 * 1.0001);
  EXPECT_LE(accel, 0.016 * 1.0001);
}

}  // namespace nav_drift_bound
