#include "auv/sim/disturbance.hpp"

#include <cmath>
#include <numbers>

namespace auv::sim {

control::Vec4 disturbance_force(const DisturbanceConfig& cfg, const double t_s) {
  if (!disturbance_active(cfg, t_s)) {
    return control::Vec4::Zero();
  }
  return disturbance_profile(cfg, t_s);
}

control::Vec4 disturbance_profile(const DisturbanceConfig& cfg, const double t_s) {
  const double phase_rad = 2.0 * std::numbers::pi * cfg.frequency_hz * t_s;
  return control::Vec4(cfg.surge_n, cfg.sway_amplitude_n * std::cos(phase_rad), cfg.heave_n,
                       cfg.yaw_amplitude_nm * std::sin(phase_rad));
}

}  // namespace auv::sim
