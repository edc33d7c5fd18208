// The navigation filter's fusions (nav_filter.hpp): each aid's measurement model, and the one
// Kalman update they share.
//
// A fusion is a model, which turns a sample into its innovation y, Jacobian H and noise R at the
// state s (nav_*_measurement below: DVL body velocity, position fix, depth, heading), then
// nav_innovation() (S = H P H' + R, its inverse and the NIS y' S^-1 y, which the filter's gate
// and drift test read), then nav_kalman_update(). The gate, the soft gate's scale and the
// innovation monitor are the filter's (nav_filter.cpp): these functions decide nothing. Pure and
// allocation-free.
#pragma once

#include <Eigen/Core>

#include "auv/firmware/estimation/nav_prediction.hpp"
#include "auv/firmware/estimation/nav_types.hpp"

namespace auv::firmware {

/// One sample's linearised model at the state it is fused into.
template <int N>
struct NavMeasurement {
  Eigen::Matrix<double, N, 1> y = Eigen::Matrix<double, N, 1>::Zero();  ///< z - h(s)
  Eigen::Matrix<double, N, kNavStates> h = Eigen::Matrix<double, N, kNavStates>::Zero();
  Eigen::Matrix<double, N, N> r = Eigen::Matrix<double, N, N>::Zero();  ///< noise covariance
};

/// The innovation statistics of a measurement against the covariance P.
template <int N>
struct NavInnovation {
  Eigen::Matrix<double, kNavStates, N> pht;  ///< P H'
  Eigen::Matrix<double, N, N> s;             ///< H P H' + R
  Eigen::Matrix<double, N, N> s_inv;
  double nis = 0.0;  ///< y' S^-1 y (NaN or inf when S is singular or y not finite)
};

template <int N>
NavInnovation<N> nav_innovation(const NavStateMat& p, const NavMeasurement<N>& m);

/// The update of (s, p) by the measurement with gain scale * P H' S^-1 (scale in (0, 1]; below 1
/// the soft gate's shrunk gain, optimal for the noise R' = S / scale - H P H'), covariance in
/// Joseph form with that R' (PSD for any gain), symmetrised; psi wrapped to (-pi, pi].
template <int N>
void nav_kalman_update(NavStateVec& s, NavStateMat& p, const NavMeasurement<N>& m,
                       const NavInnovation<N>& inn, double scale);

/// The DVL's body velocity [u v w]: y = z - (v + window_offset) (dvl_window_offset: what the
/// window-averaged sample differs from the point velocity by), R = noise^2 I.
NavMeasurement<3> nav_dvl_measurement(const NavStateVec& s, const Eigen::Vector3d& body_vel_m_s,
                                      const Eigen::Vector3d& window_offset_m_s, double noise_m_s);
/// The position fix [x y], R = noise^2 I.
NavMeasurement<2> nav_position_measurement(const NavStateVec& s, double x_m, double y_m,
                                           double noise_m);
/// Pressure depth z.
NavMeasurement<1> nav_depth_measurement(const NavStateVec& s, double depth_m, double noise_m);
/// The AHRS heading psi: the innovation wrapped to (-pi, pi] (a heading across +-pi is near).
NavMeasurement<1> nav_heading_measurement(const NavStateVec& s, double heading_rad,
                                          double noise_rad);

/// The mean of v(t + tau) - v(t) over tau in [-w/2, w/2] (w = window_ms) from the state s (taken
/// as the state at t = t_ns) and the buffered inputs: what a window-averaged DVL sample differs
/// from the point velocity by (the Coriolis term taken at v(t); trapezoids on 5 steps per half).
/// Zero when window_ms is not positive.
Eigen::Vector3d nav_dvl_window_offset(const NavPrediction& prediction, const NavImuRing& imu,
                                      const NavStateVec& s, TimeNs t_ns, double window_ms);

}  // namespace auv::firmware
