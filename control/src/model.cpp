#include "auv/control/model.hpp"

#include <cmath>

namespace auv::control {

Vec4 mass_diagonal(const VehicleParams& p) {
  return (Vec4() << p.m_u_kg, p.m_v_kg, p.m_w_kg, p.i_r_kgm2).finished();
}

Vec4 hydrodynamics_g(const VehicleParams& p, const Vec4& body_vel) {
  const double u = body_vel(kDofX);
  const double v = body_vel(kDofY);
  const double w = body_vel(kDofZ);
  const double r = body_vel(kDofYaw);
  Vec4 g;
  g(kDofX) = p.m_v_kg * v * r - p.k_u * u - p.k_uu * u * std::abs(u);
  g(kDofY) = -p.m_u_kg * u * r - p.k_v * v - p.k_vv * v * std::abs(v);
  g(kDofZ) = -p.k_w * w - p.k_ww * w * std::abs(w) + p.buoyancy_w_n;
  g(kDofYaw) = -(p.m_v_kg - p.m_u_kg) * u * v - p.k_r * r - p.k_rr * r * std::abs(r);
  return g;
}

}  // namespace auv::control
