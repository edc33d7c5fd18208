#include "auv/sim/measurement.hpp"

#include <cmath>

#include "auv/control/kinematics.hpp"

namespace auv::sim {

namespace {

constexpr double kTwoPi = 6.283185307179586;

/// A uniform double in (0, 1]: the top 53 bits of one draw, plus one, over 2^53.
double uniform_open_closed(std::mt19937_64& rng) {
  return (static_cast<double>(rng() >> 11U) + 1.0) * 0x1.0p-53;
}

}  // namespace

control::StateEstimate IdealMeasurement::measure(const double /*t_s*/, const PlantState& truth) {
  control::StateEstimate x;
  x.pose = truth.pose;
  x.pose[control::kDofYaw] = control::wrap_pi(truth.pose[control::kDofYaw]);
  x.body_vel = truth.body_vel;
  return x;
}

// rng_ is default-constructed only to be seeded by reset() from noise_seed before any draw; the
// sequence is predictable on purpose (one per seed).
// NOLINTNEXTLINE(bugprone-random-generator-seed)
GaussianNoiseMeasurement::GaussianNoiseMeasurement(const MeasurementConfig& config)
    : config_(config) {
  reset();
}

void GaussianNoiseMeasurement::reset() {
  std::seed_seq seq{static_cast<std::uint32_t>(config_.noise_seed & 0xFFFFFFFFU),
                    static_cast<std::uint32_t>(config_.noise_seed >> 32U)};
  rng_.seed(seq);
}

control::StateEstimate GaussianNoiseMeasurement::measure(const double /*t_s*/,
                                                         const PlantState& truth) {
  // Eight standard normals, two per Box-Muller pair, in the order x, y, z, yaw, u, v, w, r.
  double n[8];
  for (int i = 0; i < 8; i += 2) {
    const double radius = std::sqrt(-2.0 * std::log(uniform_open_closed(rng_)));
    const double angle = kTwoPi * uniform_open_closed(rng_);
    n[i] = radius * std::cos(angle);
    n[i + 1] = radius * std::sin(angle);
  }
  const MeasurementConfig& c = config_;
  const control::Vec4 pose_std(c.position_std_m, c.position_std_m, c.depth_std_m,
                               c.heading_std_rad);
  const control::Vec4 vel_std(c.velocity_std_m_s, c.velocity_std_m_s, c.velocity_std_m_s,
                              c.yaw_rate_std_rad_s);
  control::StateEstimate x;
  for (Eigen::Index i = 0; i < 4; ++i) {
    x.pose[i] = truth.pose[i] + pose_std[i] * n[i];
    x.body_vel[i] = truth.body_vel[i] + vel_std[i] * n[4 + i];
  }
  x.pose[control::kDofYaw] = control::wrap_pi(x.pose[control::kDofYaw]);
  return x;
}

std::unique_ptr<MeasurementModel> make_measurement(const MeasurementConfig& config) {
  if (config.noise) {
    return std::make_unique<GaussianNoiseMeasurement>(config);
  }
  return std::make_unique<IdealMeasurement>();
}

}  // namespace auv::sim
