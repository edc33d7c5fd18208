#include "auv/sim/plant.hpp"

#include <algorithm>
#include <cmath>

#include "auv/control/kinematics.hpp"
#include "auv/control/model.hpp"

namespace auv::sim {

double surface_heave_force_n(const FreeSurface& surface, const control::VehicleParams& params,
                             const double z_m) {
  if (!surface.enabled)
    return 0.0;
  const double half = 0.5 * surface.hull_height_m;
  if (z_m >= surface.z_m + half)
    return 0.0;
  const double submerged =
      std::clamp((z_m - (surface.z_m - half)) / surface.hull_height_m, 0.0, 1.0);
  const double full_buoyancy_n = surface.dry_mass_kg * surface.gravity_m_s2 - params.buoyancy_w_n;
  return (1.0 - submerged) * full_buoyancy_n;
}

PlantDerivative plant_derivative(const control::VehicleParams& params, const PlantState& state,
                                 const Vec4& force, const Vec4& rho) {
  const Vec4 mass = control::mass_diagonal(params);
  const Vec4 g = control::hydrodynamics_g(params, state.body_vel);
  PlantDerivative d;
  d.pose_rate = control::rotation_j(state.pose[control::kDofYaw]) * state.body_vel;
  d.body_acc = (g + force + rho).cwiseQuotient(mass);
  return d;
}

PlantDerivative plant_derivative(const control::VehicleParams& params, const FreeSurface& surface,
                                 const PlantState& state, const Vec4& force, const Vec4& rho) {
  const double heave_n = surface_heave_force_n(surface, params, state.pose[2]);
  if (heave_n == 0.0)
    return plant_derivative(params, state, force, rho);  // submerged: the paper's model exactly
  Vec4 f = force;
  f[2] += heave_n;  // body z is NED z in this 4-DOF model (no roll or pitch)
  return plant_derivative(params, state, f, rho);
}

namespace {

PlantState add_scaled(const PlantState& s, const PlantDerivative& d, const double scale) {
  PlantState out;
  out.pose = s.pose + scale * d.pose_rate;
  out.body_vel = s.body_vel + scale * d.body_acc;
  return out;
}

}  // namespace

PlantState rk4_step(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
                    const double t_s, const PlantState& state, const Vec4& force,
                    const double step_s) {
  return rk4_step(params, disturbance, FreeSurface{}, t_s, state, force, step_s);
}

PlantState rk4_step(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
                    const FreeSurface& surface, const double t_s, const PlantState& state,
                    const Vec4& force, const double step_s) {
  const double half = 0.5 * step_s;
  const bool active = disturbance_active(disturbance, t_s);
  const auto rho = [&](const double t) {
    return active ? disturbance_profile(disturbance, t) : Vec4::Zero().eval();
  };
  const Vec4 rho_mid = rho(t_s + half);
  const PlantDerivative k1 = plant_derivative(params, surface, state, force, rho(t_s));
  const PlantDerivative k2 =
      plant_derivative(params, surface, add_scaled(state, k1, half), force, rho_mid);
  const PlantDerivative k3 =
      plant_derivative(params, surface, add_scaled(state, k2, half), force, rho_mid);
  const PlantDerivative k4 =
      plant_derivative(params, surface, add_scaled(state, k3, step_s), force, rho(t_s + step_s));
  const double w = step_s / 6.0;
  PlantState out;
  out.pose =
      state.pose + w * (k1.pose_rate + 2.0 * k2.pose_rate + 2.0 * k3.pose_rate + k4.pose_rate);
  out.body_vel =
      state.body_vel + w * (k1.body_acc + 2.0 * k2.body_acc + 2.0 * k3.body_acc + k4.body_acc);
  return out;
}

Plant::Plant(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
             const double inner_step_max_s, const PlantState& initial, const FreeSurface& surface)
    : params_(params),
      disturbance_(disturbance),
      surface_(surface),
      inner_step_max_s_(inner_step_max_s),
      state_(initial) {}

void Plant::advance(const Vec4& force, const double t_start_s, const double period_s) {
  // The small tolerance keeps e.g. 0.05 / 0.001 at 50 steps despite rounding.
  const double ratio = period_s / inner_step_max_s_;
  const auto steps = static_cast<std::uint64_t>(std::max(1.0, std::ceil(ratio - 1e-9)));
  const double step_s = period_s / static_cast<double>(steps);
  for (std::uint64_t i = 0; i < steps; ++i) {
    const double t_s = t_start_s + static_cast<double>(i) * step_s;
    state_ = rk4_step(params_, disturbance_, surface_, t_s, state_, force, step_s);
  }
  inner_steps_ += steps;
}

}  // namespace auv::sim
