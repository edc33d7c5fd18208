// The direct loop's measurement models (auv/sim/measurement.hpp): the ideal sample, and the
// Gaussian sensor noise of a scenario's [measurement] (its statistics, its determinism per seed,
// and that the closed loop with it is reproducible and differs from the ideal one).
#include "auv/sim/measurement.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace {

using auv::control::StateEstimate;
using auv::control::Vec4;
using auv::sim::GaussianNoiseMeasurement;
using auv::sim::MeasurementConfig;
using auv::sim::PlantState;

PlantState some_state() {
  PlantState s;
  s.pose = Vec4(1.0, -2.0, 3.0, 0.5);
  s.body_vel = Vec4(0.2, -0.1, 0.05, 0.01);
  return s;
}

MeasurementConfig noisy(const std::uint64_t seed) {
  MeasurementConfig c;
  c.noise = true;
  c.noise_seed = seed;
  return c;
}

/// The eight errors (x, y, z, yaw, u, v, w, r) of one sample against the truth.
std::vector<double> errors(const StateEstimate& e, const PlantState& t) {
  std::vector<double> out;
  out.reserve(8);
  for (Eigen::Index i = 0; i < 4; ++i) {
    out.push_back(e.pose[i] - t.pose[i]);
  }
  for (Eigen::Index i = 0; i < 4; ++i) {
    out.push_back(e.body_vel[i] - t.body_vel[i]);
  }
  return out;
}

TEST(Measurement, IdealIsTheTruthWithWrappedHeading) {
  auv::sim::IdealMeasurement m;
  PlantState s = some_state();
  s.pose[3] = 3.0 * std::numbers::pi;
  const StateEstimate e = m.measure(0.0, s);
  EXPECT_EQ(e.pose.head<3>(), s.pose.head<3>());
  EXPECT_NEAR(e.pose[3], std::numbers::pi, 1e-12);
  EXPECT_EQ(e.body_vel, s.body_vel);
  EXPECT_FALSE(e.has_body_acc);
}

TEST(Measurement, FactoryFollowsTheNoiseKey) {
  MeasurementConfig c;
  EXPECT_NE(dynamic_cast<auv::sim::IdealMeasurement*>(auv::sim::make_measurement(c).get()),
            nullptr);
  c.noise = true;
  EXPECT_NE(dynamic_cast<GaussianNoiseMeasurement*>(auv::sim::make_measurement(c).get()), nullptr);
}

// 40,000 samples: each signal's sample mean within 4 standard errors of 0, its standard deviation
// within 2 % of the configured one (the standard error of a std estimate is about 0.35 % here),
// and the correlation of every pair of signals below 0.03 (about 6 standard errors).
TEST(Measurement, NoiseHasTheConfiguredStatistics) {
  const MeasurementConfig c = noisy(17);
  const std::vector<double> std_dev = {c.position_std_m,   c.position_std_m,    c.depth_std_m,
                                       c.heading_std_rad,  c.velocity_std_m_s,  c.velocity_std_m_s,
                                       c.velocity_std_m_s, c.yaw_rate_std_rad_s};
  GaussianNoiseMeasurement m(c);
  const PlantState s = some_state();
  constexpr int kN = 40'000;
  std::vector<double> sum(8, 0.0);
  std::vector<std::vector<double>> cross(8, std::vector<double>(8, 0.0));
  for (int k = 0; k < kN; ++k) {
    const std::vector<double> e = errors(m.measure(0.05 * k, s), s);
    for (std::size_t i = 0; i < 8; ++i) {
      const double z = e[i] / std_dev[i];
      sum[i] += z;
      for (std::size_t j = 0; j < 8; ++j) {
        cross[i][j] += z * e[j] / std_dev[j];
      }
    }
  }
  for (std::size_t i = 0; i < 8; ++i) {
    const double mean = sum[i] / kN;
    EXPECT_LT(std::abs(mean), 4.0 / std::sqrt(kN)) << "signal " << i;
    EXPECT_NEAR(std::sqrt(cross[i][i] / kN - mean * mean), 1.0, 0.02) << "signal " << i;
    for (std::size_t j = 0; j < i; ++j) {
      EXPECT_LT(std::abs(cross[i][j] / kN), 0.03) << "signals " << i << ", " << j;
    }
  }
}

TEST(Measurement, NoiseIsDeterministicPerSeedAndRestartsOnReset) {
  GaussianNoiseMeasurement a(noisy(5));
  GaussianNoiseMeasurement b(noisy(5));
  GaussianNoiseMeasurement other(noisy(6));
  const PlantState s = some_state();
  std::vector<StateEstimate> first;
  int differ = 0;
  for (int k = 0; k < 100; ++k) {
    const StateEstimate ea = a.measure(0.0, s);
    const StateEstimate eb = b.measure(0.0, s);
    EXPECT_EQ(ea.pose, eb.pose);
    EXPECT_EQ(ea.body_vel, eb.body_vel);
    differ += other.measure(0.0, s).pose != ea.pose ? 1 : 0;
    first.push_back(ea);
  }
  EXPECT_EQ(differ, 100);
  a.reset();
  for (int k = 0; k < 100; ++k) {
    const StateEstimate e = a.measure(0.0, s);
    EXPECT_EQ(e.pose, first[static_cast<std::size_t>(k)].pose) << k;
    EXPECT_EQ(e.body_vel, first[static_cast<std::size_t>(k)].body_vel) << k;
  }
}

// Each signal has its own draws: a zero deviation gives that signal exactly, and changing one
// deviation leaves the noise of the others as it was. The noisy heading is wrapped.
TEST(Measurement, SignalsAreIndependentAndHeadingWrapped) {
  MeasurementConfig c = noisy(9);
  MeasurementConfig c2 = c;
  c2.depth_std_m = 0.0;
  c2.heading_std_rad = 0.5;
  GaussianNoiseMeasurement a(c);
  GaussianNoiseMeasurement b(c2);
  PlantState s = some_state();
  s.pose[3] = std::numbers::pi - 1e-3;
  int wrapped = 0;
  for (int k = 0; k < 200; ++k) {
    const StateEstimate ea = a.measure(0.0, s);
    const StateEstimate eb = b.measure(0.0, s);
    EXPECT_EQ(ea.pose[0], eb.pose[0]);
    EXPECT_EQ(ea.pose[1], eb.pose[1]);
    EXPECT_EQ(eb.pose[2], s.pose[2]);
    EXPECT_EQ(ea.body_vel, eb.body_vel);
    EXPECT_GT(eb.pose[3], -std::numbers::pi);
    EXPECT_LE(eb.pose[3], std::numbers::pi);
    wrapped += eb.pose[3] < 0.0 ? 1 : 0;
  }
  EXPECT_GT(wrapped, 50);  // about half the samples cross pi and come back near -pi
}

auv::sim::ScenarioConfig spiral(const std::vector<std::string>& sets) {
  const std::string text =
      "[sim]\nduration_s = 10.0\nsample_period_s = 0.05\ncontrollers = [\"gsta_tde\", "
      "\"nominal_gsta\"]\n[trajectory]\nkind = \"spiral\"\n";
  const auv::sim::ScenarioLoad load = auv::sim::load_scenario_text(text, "noise.toml", sets);
  EXPECT_TRUE(load.config.has_value()) << load.error;
  return load.config.value_or(auv::sim::ScenarioConfig{});
}

double rms_of(const std::vector<std::string>& sets, const int controller) {
  const auv::sim::ScenarioConfig c = spiral(sets);
  const std::unique_ptr<auv::sim::MeasurementModel> m = auv::sim::make_measurement(c.measurement);
  const auv::sim::ScenarioRun run = auv::sim::run_scenario(c, *m);
  return auv::sim::compute_metrics(c, run)[static_cast<std::size_t>(controller)]
      .position_rms_after_transient_m;
}

// The closed loop with noise: the same seed gives the same run bit for bit, another seed
// another one, both differ from the ideal loop and stay bounded.
TEST(Measurement, NoisyClosedLoopIsReproducible) {
  const double ideal = rms_of({}, 0);
  const double a = rms_of({"measurement.noise=true", "measurement.noise_seed=3"}, 0);
  const double a2 = rms_of({"measurement.noise=true", "measurement.noise_seed=3"}, 0);
  const double b = rms_of({"measurement.noise=true", "measurement.noise_seed=4"}, 0);
  EXPECT_EQ(a, a2);
  EXPECT_NE(a, b);
  EXPECT_NE(a, ideal);
  EXPECT_TRUE(std::isfinite(a) && std::isfinite(b));
  EXPECT_LT(a, 0.2);
  // The ideal default is untouched by the noise keys while noise = false.
  EXPECT_EQ(rms_of({"measurement.noise_seed=3", "measurement.position_std_m=1.0"}, 0), ideal);
}

}  // namespace
