#include "auv/firmware/estimation/nav_fusion.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "auv/control/kinematics.hpp"

namespace auv::firmware {

using control::wrap_pi;  // (-pi, pi], the project's one convention

template <int N>
NavInnovation<N> nav_innovation(const NavStateMat& p, const NavMeasurement<N>& m) {
  NavInnovation<N> inn;
  inn.pht = p * m.h.transpose();
  inn.s = m.h * inn.pht + m.r;
  inn.s_inv = inn.s.inverse();
  inn.nis = m.y.dot(inn.s_inv * m.y);
  return inn;
}

template <int N>
void nav_kalman_update(NavStateVec& s, NavStateMat& p, const NavMeasurement<N>& m,
                       const NavInnovation<N>& inn, double scale) {
  const Eigen::Matrix<double, kNavStates, N> k = scale * (inn.pht * inn.s_inv);
  const Eigen::Matrix<double, N, N> r_eff = m.r + (1.0 / scale - 1.0) * inn.s;
  s += k * m.y;
  // (I - K H) P (I - K H)' by associativity, in O(n^2 N): A = P - K (H P), then A - (A H') K'.
  const NavStateMat a = p - k * (m.h * p);
  p = a - (a * m.h.transpose()) * k.transpose() + k * r_eff * k.transpose();
  p = 0.5 * (p + p.transpose()).eval();
  s(kNavPsi) = wrap_pi(s(kNavPsi));
}

template NavInnovation<1> nav_innovation<1>(const NavStateMat&, const NavMeasurement<1>&);
template NavInnovation<2> nav_innovation<2>(const NavStateMat&, const NavMeasurement<2>&);
template NavInnovation<3> nav_innovation<3>(const NavStateMat&, const NavMeasurement<3>&);
template void nav_kalman_update<1>(NavStateVec&, NavStateMat&, const NavMeasurement<1>&,
                                   const NavInnovation<1>&, double);
template void nav_kalman_update<2>(NavStateVec&, NavStateMat&, const NavMeasurement<2>&,
                                   const NavInnovation<2>&, double);
template void nav_kalman_update<3>(NavStateVec&, NavStateMat&, const NavMeasurement<3>&,
                                   const NavInnovation<3>&, double);

NavMeasurement<3> nav_dvl_measurement(const NavStateVec& s, const Eigen::Vector3d& body_vel_m_s,
                                      const Eigen::Vector3d& window_offset_m_s, double noise_m_s) {
  NavMeasurement<3> m;
  m.h(0, kNavU) = m.h(1, kNavV) = m.h(2, kNavW) = 1.0;
  m.y = body_vel_m_s - (s.segment<3>(kNavU) + window_offset_m_s);
  m.r = Eigen::Matrix3d::Identity() * (noise_m_s * noise_m_s);
  return m;
}

NavMeasurement<2> nav_position_measurement(const NavStateVec& s, double x_m, double y_m,
                                           double noise_m) {
  NavMeasurement<2> m;
  m.h(0, kNavX) = m.h(1, kNavY) = 1.0;
  m.y = Eigen::Vector2d(x_m - s(kNavX), y_m - s(kNavY));
  m.r = Eigen::Matrix2d::Identity() * (noise_m * noise_m);
  return m;
}

NavMeasurement<1> nav_depth_measurement(const NavStateVec& s, double depth_m, double noise_m) {
  NavMeasurement<1> m;
  m.h(0, kNavZ) = 1.0;
  m.y(0) = depth_m - s(kNavZ);
  m.r(0, 0) = noise_m * noise_m;
  return m;
}

NavMeasurement<1> nav_heading_measurement(const NavStateVec& s, double heading_rad,
                                          double noise_rad) {
  NavMeasurement<1> m;
  m.h(0, kNavPsi) = 1.0;
  m.y(0) = wrap_pi(heading_rad - s(kNavPsi));
  m.r(0, 0) = noise_rad * noise_rad;
  return m;
}

Eigen::Vector3d nav_dvl_window_offset(const NavPrediction& prediction, const NavImuRing& imu,
                                      const NavStateVec& s, TimeNs t_ns, double window_ms) {
  const double window_s = window_ms * 1e-3;
  if (!(window_s > 0.0)) {
    return Eigen::Vector3d::Zero();
  }
  constexpr int kDvlWindowSteps = 5;
  const double dt = 0.5 * window_s / kDvlWindowSteps;
  const Eigen::Vector3d v0 = s.segment<3>(kNavU);
  const auto vdot = [&](const Eigen::Vector3d& v, TimeNs t) {
    const NavInput u = prediction.input_at(imu, t);
    const double r = u.r_rad_s - s(kNavBr);
    const Eigen::Vector3d acc =
        u.accel_fresh ? Eigen::Vector3d(u.accel - s.segment<3>(kNavBax)) : Eigen::Vector3d::Zero();
    return Eigen::Vector3d(acc.x() + r * v.y(), acc.y() - r * v.x(), acc.z());
  };
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const double dir : {-1.0, 1.0}) {
    Eigen::Vector3d v = v0;
    Eigen::Vector3d prev = Eigen::Vector3d::Zero();
    for (int j = 0; j < kDvlWindowSteps; ++j) {
      const TimeNs t_mid = t_ns + static_cast<TimeNs>(std::llround(dir * (j + 0.5) * dt * 1e9));
      v += dir * dt * vdot(v, t_mid);
      const Eigen::Vector3d d = v - v0;
      sum += 0.5 * (prev + d) * dt;
      prev = d;
    }
  }
  return sum / window_s;
}

}  // namespace auv::firmware
