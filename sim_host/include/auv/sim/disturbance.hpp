// External disturbances of paper section 5.1, added to the generalized force in the plant:
//   rho_u = surge_n, rho_v = sway_amplitude_n cos(2 pi f t), rho_w = heave_n,
//   rho_r = yaw_amplitude_nm sin(2 pi f t), active for t >= start_s (t is absolute simulation
//   time, so the sinusoids' phase is that of t, not of t - start_s, as in the paper).
#pragma once

#include "auv/control/types.hpp"

namespace auv::sim {

struct DisturbanceConfig {
  bool enabled = false;
  double start_s = 15.0;
  double surge_n = -3.0;          ///< rho_u, constant
  double sway_amplitude_n = 2.0;  ///< rho_v amplitude (cosine)
  double heave_n = -5.0;          ///< rho_w, constant
  double yaw_amplitude_nm = 3.0;  ///< rho_r amplitude (sine)
  double frequency_hz = 10.0;     ///< f of both sinusoids
};

/// rho(t) in body frame [N, N, N, N m]; zero when disabled or before start_s. Pure.
control::Vec4 disturbance_force(const DisturbanceConfig& cfg, double t_s);

/// The profile of rho at t_s whatever start_s and enabled say (the plant decides activity once
/// per inner step, see plant.hpp). Pure.
control::Vec4 disturbance_profile(const DisturbanceConfig& cfg, double t_s);

/// True when rho(t) is being applied at t_s.
inline bool disturbance_active(const DisturbanceConfig& cfg, double t_s) {
  return cfg.enabled && t_s >= cfg.start_s;
}

}  // namespace auv::sim
