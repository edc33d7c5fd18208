// Fixed-size types shared by every control law. Header-only, Eigen only.
//
// Frames and units (used everywhere in the project):
//   inertial frame: North-East-Down; z is depth in m, positive down; psi is yaw in rad.
//   pose  xi1 = zeta1 = [x_m, y_m, z_m, psi_rad]            (inertial)
//   body velocity xi2 = [u_m_s, v_m_s, w_m_s, r_rad_s]      (body frame)
//   generalized force F = [F_u_n, F_v_n, F_w_n, T_r_nm]      (body frame)
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace auv::control {

using Vec4 = Eigen::Matrix<double, 4, 1>;
using Mat4 = Eigen::Matrix<double, 4, 4>;

/// Index of each degree of freedom inside a Vec4 (x/u, y/v, z/w, yaw/r).
enum Dof : Eigen::Index { kDofX = 0, kDofY = 1, kDofZ = 2, kDofYaw = 3 };

/// One sample of a desired trajectory: zeta1_d and its first two time derivatives (inertial).
struct ReferenceSample {
  Vec4 pos = Vec4::Zero();  ///< [m, m, m, rad]
  Vec4 vel = Vec4::Zero();  ///< [m/s, m/s, m/s, rad/s]
  Vec4 acc = Vec4::Zero();  ///< [m/s^2, m/s^2, m/s^2, rad/s^2]
};

/// The state a controller is given: measured or estimated, never simulator truth in firmware.
struct StateEstimate {
  Vec4 pose = Vec4::Zero();      ///< xi1 [x_m, y_m, z_m, psi_rad], inertial
  Vec4 body_vel = Vec4::Zero();  ///< xi2 [u_m_s, v_m_s, w_m_s, r_rad_s], body
  /// Mean of d xi2/dt over the sampling period that ends now [m/s^2, m/s^2, m/s^2, rad/s^2],
  /// when the estimator measures it (the firmware's navigation filter, from the AHRS). The TDE
  /// then uses it instead of differencing consecutive body_vel samples. Ignored when
  /// has_body_acc is false (the paper's direct loop).
  Vec4 body_acc = Vec4::Zero();
  bool has_body_acc = false;
};

/// What one controller step produces. `force` is what the controller asks for after its own
/// optional limits; the rest is for telemetry and logs.
struct ControlOutput {
  Vec4 force = Vec4::Zero();         ///< generalized force [N, N, N, N m], body frame
  Vec4 error = Vec4::Zero();         ///< e = zeta1_d - zeta1, yaw wrapped to (-pi, pi]
  Vec4 sigma = Vec4::Zero();         ///< sliding variable sigma = de + Gamma e (zero for PID)
  Vec4 tde_estimate = Vec4::Zero();  ///< Delta * Hhat added to F (zero where not used)
  std::uint8_t saturated_mask = 0;   ///< bit i set: axis i hit its force limit this step
  bool valid = true;  ///< false when an input or the output was non-finite; force is then zero
};

/// Hydrodynamic and rigid-body parameters of the 4-DOF model (paper eqs 3-10, Table 1).
/// Masses include added mass. Drag terms: -k x - k_q x|x|.
struct VehicleParams {
  double m_u_kg = 391.5;
  double m_v_kg = 693.6;
  double m_w_kg = 639.6;
  /// Not in the paper. Rigid-body 81.55 kg m^2 (public Cyclops Gazebo model, 0.2 m (x^2 + y^2))
  /// plus 54.2 kg m^2 added inertia from strip theory on the Table 1 added masses
  /// (a_v L^2/12 + a_u B^2/12, L = 1.048 m, B = 0.87 m). See docs/control.md.
  double i_r_kgm2 = 135.7;
  double k_u = 16.0;    ///< N/(m/s)
  double k_uu = 229.4;  ///< N/(m/s)^2
  double k_v = 131.8;
  double k_vv = 328.3;
  double k_w = 65.6;
  double k_ww = 296.8;
  /// N m/(rad/s), not in the paper: strip theory on k_v, k_u (k_v L^2/12 + k_u B^2/12).
  double k_r = 13.07;
  /// N m/(rad/s)^2, not in the paper: strip theory on k_vv, k_uu (k_vv L^3/32 + k_uu B^3/32).
  double k_rr = 16.53;
  double buoyancy_w_n = -5.0;  ///< W of eq 5, net buoyancy along body z (down positive)
};

}  // namespace auv::control
