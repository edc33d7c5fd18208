// The measurement path: what the controller is given of the true plant state each period.
// Replaceable: the runner only sees MeasurementModel. Two implementations: the ideal sampled full
// state (the default) and the same with white Gaussian sensor noise (a scenario's [measurement]
// noise = true, docs/simulator.md "Measurement noise"). Rates, latency and the CAN path are
// auv-sim can's (sim_host/can_node), not this loop's.
#pragma once

#include <cstdint>
#include <memory>
#include <random>

#include "auv/control/types.hpp"
#include "auv/sim/plant.hpp"

namespace auv::sim {

class MeasurementModel {
 public:
  virtual ~MeasurementModel() = default;
  /// Called once before each run (per controller) so every run sees the same sensor history.
  virtual void reset() = 0;
  /// The estimate the controller gets at sampling instant t_s, given the true state then.
  virtual control::StateEstimate measure(double t_s, const PlantState& truth) = 0;
};

/// Full state sampled exactly at the sampling instant, no noise, no delay. Heading is wrapped to
/// (-pi, pi] as a heading sensor would report it.
class IdealMeasurement final : public MeasurementModel {
 public:
  void reset() override {}
  control::StateEstimate measure(double t_s, const PlantState& truth) override;
};

/// Largest noise_seed: every integer up to 2^53 is exact in the double the loader reads.
inline constexpr std::uint64_t kMaxNoiseSeed = std::uint64_t{1} << 53U;

/// A scenario's [measurement] section. The standard deviations default to the shipped CAN node's
/// sensor figures (sim_host/can_node/config/sensors_default.toml), applied here once per
/// controller period Ts rather than at each sensor's own rate.
struct MeasurementConfig {
  bool noise = false;                 ///< false: IdealMeasurement; true: GaussianNoiseMeasurement
  std::uint64_t noise_seed = 1;       ///< seeds the noise generator, 0..kMaxNoiseSeed
  double position_std_m = 0.02;       ///< x and y (the DVL navigation fix, [position] noise_m)
  double depth_std_m = 0.005;         ///< z (pressure sensor, [depth] noise_m)
  double heading_std_rad = 0.003;     ///< yaw (AHRS, [ahrs] heading_noise_rad)
  double velocity_std_m_s = 0.003;    ///< u, v and w (DVL, [dvl] noise_m_s)
  double yaw_rate_std_rad_s = 0.002;  ///< r (AHRS gyro, [ahrs] yaw_rate_noise_rad_s)
};

/// The ideal measurement plus independent zero-mean white Gaussian noise on each of the eight
/// signals (x, y, z, yaw, u, v, w, r) at every sample, with the standard deviations of `config`;
/// the noisy heading is wrapped to (-pi, pi]. Deterministic per noise_seed on every platform: the
/// generator is std::mt19937_64 (specified exactly by the C++ standard) seeded by
/// std::seed_seq{seed_lo32, seed_hi32}, and each sample draws 8 uniforms and turns them into 8
/// normals by the Box-Muller transform written here (std::normal_distribution's algorithm is
/// implementation-defined), always in the order x, y, z, yaw, u, v, w, r, so changing one
/// deviation never changes the noise of another signal. reset() restarts the sequence: every
/// controller of a run sees the same noise.
class GaussianNoiseMeasurement final : public MeasurementModel {
 public:
  explicit GaussianNoiseMeasurement(const MeasurementConfig& config);
  void reset() override;
  control::StateEstimate measure(double t_s, const PlantState& truth) override;

 private:
  MeasurementConfig config_;
  std::mt19937_64 rng_;
};

/// The model a scenario's [measurement] selects.
std::unique_ptr<MeasurementModel> make_measurement(const MeasurementConfig& config);

}  // namespace auv::sim
