// The 4-DOF hydrodynamic model of eqs 3-6 and 15-18 as pure functions. Used by the full-model
// oracle controller and by the simulator's plant.
#pragma once

#include "auv/control/types.hpp"

namespace auv::control {

/// M = diag(m_u, m_v, m_w, I_r) as a vector.
Vec4 mass_diagonal(const VehicleParams& p);
/// G(xi2) of eqs 15-18 plus the buoyancy W in heave: M dxi2 = G(xi2) + F + rho.
Vec4 hydrodynamics_g(const VehicleParams& p, const Vec4& body_vel);

}  // namespace auv::control
