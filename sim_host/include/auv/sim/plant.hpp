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

/// Time derivative of the state at t_s for a given force and disturbance force rho:
/// returns {d xi1/dt, d xi2/dt}. Pure.
struct PlantDerivative {
  Vec4 pose_rate = Vec4::Zero();
  Vec4 body_acc = Vec4::Zero();
};
PlantDerivative plant_derivative(const control::VehicleParams& params, const PlantState& state,
                                 const Vec4& force, const Vec4& rho);

/// One RK4 step of length step_s from t_s with the force held constant. Whether the disturbance
/// acts is decided once per step, at its start t_s (so its onset snaps to the first inner step
/// that starts at or after start_s, and no stage of an earlier step sees it); within an active
/// step rho is evaluated at each stage time. Pure.
PlantState rk4_step(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
                    double t_s, const PlantState& state, const Vec4& force, double step_s);

class Plant {
 public:
  /// Preconditions: params masses > 0, inner_step_max_s > 0 (checked by the scenario loader).
  Plant(const control::VehicleParams& params, const DisturbanceConfig& disturbance,
        double inner_step_max_s, const PlantState& initial);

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
  double inner_step_max_s_;
  PlantState state_;
  std::uint64_t inner_steps_ = 0;
};

}  // namespace auv::sim
