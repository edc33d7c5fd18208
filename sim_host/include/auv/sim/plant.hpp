// The 4-DOF plant of paper eqs 3-10 (DESIGN.md section 2): M dxi2 = G(xi2) + F + rho(t),
// d xi1 = J(psi) xi2, integrated with classical RK4 at a fixed inner step while the generalized
// force is held constant over each sampling period (zero-order hold).
//
// The hydrodynamics (G, M, J) come from auv_control's model.hpp/kinematics.hpp, so the simulated
// vehicle and the full-model oracle share one model; tests/sim/ checks that model against closed
// forms. Host code, but allocation-free per step: safe to call inside a timed loop.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "auv/control/types.hpp"
#include "auv/sim/disturbance.hpp"

namespace auv::sim {

using control::Vec4;

/// True vehicle state. pose = xi1 [x_m, y_m, z_m, psi_rad] (inertial, NED, psi NOT wrapped: it
/// is integrated continuously); body_vel = xi2 [u_m_s, v_m_s, w_m_s, r_rad_s] (body).
struct PlantState {
  Vec4 pose = Vec4::Zero();
  Vec4 body_vel = Vec4::Zero();
};

/// The free surface (scenario table [surface], docs/simulator.md "Free surface"): the water ends
/// at the NED depth z_m (z down positive, so a surface above the origin has z_m < 0). The hull is
/// a prism of height hull_height_m centred on the vehicle's reference point: fully submerged for
/// z >= z_m + hull_height_m / 2, fully out of the water for z <= z_m - hull_height_m / 2, and in
/// between its submerged fraction f is linear in z. The displaced water's weight scales with f:
/// fully submerged the heave force is the model's W (buoyancy_w_n, net of the weight), and the
/// part of the hull above the water adds (1 - f) (m g - W), the buoyancy it no longer has. So a
/// positively buoyant vehicle (W < 0) floats where (1 - f)(m g - W) = -W, a few millimetres of
/// hull out of the water. The drag and added mass keep their submerged values (a simple model).
/// Disabled, the water has no end (the paper's model).
struct FreeSurface {
  bool enabled = false;
  double z_m = -1.5;           ///< NED depth of the surface (m)
  double hull_height_m = 0.6;  ///< vertical extent of the hull (m), > 0
  double dry_mass_kg = 219.8;  ///< rigid-body mass m (Table 1), without added mass
  double gravity_m_s2 = 9.81;
};

/// Heave force (N, down positive) the free surface adds at depth z_m to the fully submerged
/// model: 0 while the hull is fully submerged (or the surface disabled), up to m g - W with the
/// hull fully out of the water. Pure.
double surface_heave_force_n(const FreeSurface& surface, const control::VehicleParams& params,
                             double z_m);

/// Time derivative of the state at t_s for a given force and disturbance force rho:
/// returns {d xi1/dt, d xi2/dt}. Pure.
struct PlantDerivative {
  Vec4 pose_rate = Vec4::Zero();
  Vec4 body_acc = Vec4::Zero();
};
PlantDerivative plant_derivative(const control::VehicleParams& params, const PlantState& state,
                                 const Vec4& force, const Vec4& rho);
/// The same with the free surface's heave force added (surface_heave_force_n at state z).
PlantDerivative plant_derivative(const control::VehicleParams& params, const FreeSurface& surface,
                                 const PlantState& state, const Vec4& force, const Vec4& rho);

/// One RK4 step of length step_s from t_s with the force held constant. Whether the disturbance
/// acts is decided once per step, at its start t_s (so its onset snaps to the first inner step
/// that starts at or after start_s, and no stage of an earlier step sees it); within an active
/// step rho is evaluated at each stage time. Pure.
PlantState rk4_step(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
                    double t_s, const PlantState& state, const Vec4& force, double step_s);
/// The same with a free surface.
PlantState rk4_step(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
                    const FreeSurface& surface, double t_s, const PlantState& state,
                    const Vec4& force, double step_s);

class Plant {
 public:
  /// Preconditions: params masses > 0, inner_step_max_s > 0 (checked by the scenario loader).
  Plant(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
        double inner_step_max_s, const PlantState& initial, const FreeSurface& surface = {});

  /// Advances from t_start_s over period_s with `force` held (ZOH), in
  /// n = ceil(period_s / inner_step_max_s) equal RK4 steps of period_s / n. The caller owns time
  /// (lock-step): t_start_s is the absolute simulation time of the period's start.
  void advance(const Vec4& force, double t_start_s, double period_s);

  const PlantState& state() const { return state_; }
  void set_state(const PlantState& s) { state_ = s; }
  /// Inner RK4 steps taken so far (for benchmarks and logs).
  std::uint64_t inner_steps() const { return inner_steps_; }
  const control::VehicleParams& params() const { return params_; }

 private:
  control::VehicleParams params_;
  DisturbanceConfig disturbance_;
  FreeSurface surface_;
  double inner_step_max_s_;
  PlantState state_;
  std::uint64_t inner_steps_ = 0;
};

}  // namespace auv::sim
