#include "auv/firmware/estimation/nav_prediction.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace auv::firmware {
namespace {

using hal::ms_to_ns;
using hal::ns_to_s;

/// The few non-zero entries of G = (F - I) / dt for the transition F over dt (at most 20).
struct SparseJacobian {
  struct Entry {
    Eigen::Index row;
    Eigen::Index col;
    double value;
  };
  std::array<Entry, 20> e{};
  std::size_t n = 0;
  void add(Eigen::Index r, Eigen::Index c, double v) { e[n++] = Entry{r, c, v}; }
  /// A * X.
  NavStateMat times(const NavStateMat& x) const {
    NavStateMat y = NavStateMat::Zero();
    for (std::size_t k = 0; k < n; ++k) {
      y.row(e[k].row) += e[k].value * x.row(e[k].col);
    }
    return y;
  }
};

/// The entry at position i of the ring (from the oldest), or nullptr past either end.
const NavImuRing::Entry* entry_at(const NavImuRing& imu, std::size_t i) {
  return i < imu.size() ? &imu.from_oldest(i) : nullptr;
}

}  // namespace

NavPrediction::NavPrediction(const NavFilterConfig& cfg)
    : imu_timeout_ns_(ms_to_ns(cfg.imu_timeout_ms)),
      cov_step_ns_(ms_to_ns(kCovStepMaxMs)),
      accel_noise_m_s2_rt_hz_(cfg.accel_noise_m_s2_rt_hz),
      accel_missing_noise_m_s2_rt_hz_(cfg.accel_missing_noise_m_s2_rt_hz),
      accel_bias_noise_m_s3_rt_hz_(cfg.accel_bias_noise_m_s3_rt_hz),
      gyro_noise_rad_s_rt_hz_(cfg.gyro_noise_rad_s_rt_hz),
      gyro_bias_noise_rad_s2_rt_hz_(cfg.gyro_bias_noise_rad_s2_rt_hz),
      position_noise_m_rt_s_(cfg.position_noise_m_rt_s) {}

NavInput NavPrediction::input_of(const NavImuSample& s, TimeNs t_ns) const {
  NavInput u;
  u.r_rad_s = s.r_rad_s;
  u.accel = s.accel;
  u.accel_fresh = s.any_accel && t_ns - s.accel_t_ns <= imu_timeout_ns_;
  return u;
}

NavInput NavPrediction::interpolate(const NavImuRing::Entry* a, const NavImuRing::Entry* b,
                                    TimeNs t_ns) const {
  if (a == nullptr && b == nullptr) {
    return NavInput{};
  }
  if (a == nullptr) {
    return input_of(b->value, b->t_ns);
  }
  if (b == nullptr || b->t_ns <= a->t_ns) {
    return input_of(a->value, t_ns);
  }
  const double w = std::clamp(ns_to_s(t_ns - a->t_ns) / ns_to_s(b->t_ns - a->t_ns), 0.0, 1.0);
  NavInput u = input_of(b->value, b->t_ns);  // b's acceleration covers (a, b]
  u.r_rad_s = a->value.r_rad_s + w * (b->value.r_rad_s - a->value.r_rad_s);
  return u;
}

NavInput NavPrediction::input_at(const NavImuRing& imu, TimeNs t_ns) const {
  const std::size_t j = imu.first_after(t_ns);
  return interpolate(j > 0 ? entry_at(imu, j - 1) : nullptr, entry_at(imu, j), t_ns);
}

void NavPrediction::mean_step(NavStateVec& s, double r0_rad_s, double r1_rad_s,
                              const Eigen::Vector3d& accel, bool accel_fresh, double dt) {
  const double r = 0.5 * (r0_rad_s + r1_rad_s) - s(kNavBr);
  const Eigen::Vector3d acc =
      accel_fresh ? Eigen::Vector3d(accel - s.segment<3>(kNavBax)) : Eigen::Vector3d::Zero();
  const Eigen::Vector3d v0 = s.segment<3>(kNavU);
  const auto vdot = [&](const Eigen::Vector3d& v) {
    return Eigen::Vector3d(acc.x() + r * v.y(), acc.y() - r * v.x(), acc.z());
  };
  const Eigen::Vector3d vmid = v0 + 0.5 * dt * vdot(v0);
  const Eigen::Vector3d v1 = v0 + dt * vdot(vmid);
  const double psi_mid = s(kNavPsi) + 0.5 * r * dt;
  const double c = std::cos(psi_mid);
  const double sn = std::sin(psi_mid);
  s(kNavX) += dt * (c * vmid.x() - sn * vmid.y());
  s(kNavY) += dt * (sn * vmid.x() + c * vmid.y());
  s(kNavZ) += dt * vmid.z();
  s(kNavPsi) += r * dt;
  s.segment<3>(kNavU) = v1;
}

void NavPrediction::propagate_mean(const NavImuRing& imu, NavStateVec& s, TimeNs t0_ns,
                                   TimeNs t1_ns) const {
  if (t1_ns <= t0_ns) {
    return;
  }
  std::size_t j = imu.first_after(t0_ns);
  const NavImuRing::Entry* prev = j > 0 ? entry_at(imu, j - 1) : nullptr;
  const NavImuRing::Entry* next = entry_at(imu, j);
  TimeNs ta = t0_ns;
  double ra = interpolate(prev, next, t0_ns).r_rad_s;
  while (ta < t1_ns) {
    // The acceleration of a sample is its mean over the interval that ends at its time: the
    // segment [ta, tb] takes the first sample at or after tb (the newest one beyond the buffer).
    const NavImuRing::Entry* cover = next != nullptr ? next : prev;
    const bool fresh =
        cover != nullptr && cover->value.any_accel &&
        (next != nullptr ? next->t_ns : t1_ns) - cover->value.accel_t_ns <= imu_timeout_ns_;
    const Eigen::Vector3d accel = cover != nullptr ? cover->value.accel : Eigen::Vector3d::Zero();
    TimeNs tb = t1_ns;
    double rb = 0.0;
    if (next != nullptr && next->t_ns < t1_ns) {
      tb = next->t_ns;
      rb = next->value.r_rad_s;
      prev = next;
      ++j;
      next = entry_at(imu, j);
    } else {
      rb = interpolate(prev, next, t1_ns).r_rad_s;
    }
    // Sub-steps of at most kMeanStepNs: the midpoint rule turns the Coriolis rotation by r dt
    // into a growth of sqrt(1 + (r dt)^4 / 4) per step (x128 in speed over one 1 s step at
    // 16 rad/s); at 20 ms it is at most 1 + 1.3e-3 (16 rad/s), and an AHRS at 50 Hz or faster
    // is never cut.
    constexpr TimeNs kMeanStepNs = 20'000'000;
    const TimeNs seg_ns = tb - ta;
    const TimeNs n = (seg_ns + kMeanStepNs - 1) / kMeanStepNs;
    TimeNs t = ta;
    double r_t = ra;
    for (TimeNs k = 1; k <= n; ++k) {
      const TimeNs t_next = ta + seg_ns * k / n;
      const double r_next = ra + (rb - ra) * static_cast<double>(k) / static_cast<double>(n);
      mean_step(s, r_t, r_next, accel, fresh, ns_to_s(t_next - t));
      t = t_next;
      r_t = r_next;
    }
    ta = tb;
    ra = rb;
  }
}

void NavPrediction::propagate_cov(NavStateMat& p, const NavStateVec& s, const NavInput& u,
                                  double dt_s) const {
  if (!(dt_s > 0.0)) {
    return;
  }
  const double c = std::cos(s(kNavPsi));
  const double sn = std::sin(s(kNavPsi));
  const double uu = s(kNavU);
  const double vv = s(kNavV);
  const double r = u.r_rad_s - s(kNavBr);
  // F = I + dt G. The u-v block of F is the exact rotation by r dt (first order it would be
  // [[1, r dt], [-r dt, 1]], whose eigenvalues grow as sqrt(1 + (r dt)^2) per step: P x257 over
  // a 1 s step at 16 rad/s); every other coupling feeds forward (biases -> psi, u, v, w -> x, y,
  // z), so F's eigenvalues keep magnitude 1 and no interval makes P grow exponentially.
  const double rot_c = std::cos(r * dt_s);
  const double rot_s = std::sin(r * dt_s);
  SparseJacobian a;
  a.add(kNavX, kNavPsi, -sn * uu - c * vv);
  a.add(kNavX, kNavU, c);
  a.add(kNavX, kNavV, -sn);
  a.add(kNavY, kNavPsi, c * uu - sn * vv);
  a.add(kNavY, kNavU, sn);
  a.add(kNavY, kNavV, c);
  a.add(kNavZ, kNavW, 1.0);
  a.add(kNavPsi, kNavBr, -1.0);
  a.add(kNavU, kNavU, (rot_c - 1.0) / dt_s);
  a.add(kNavU, kNavV, rot_s / dt_s);
  a.add(kNavU, kNavBr, -vv);
  a.add(kNavV, kNavU, -rot_s / dt_s);
  a.add(kNavV, kNavV, (rot_c - 1.0) / dt_s);
  a.add(kNavV, kNavBr, uu);
  if (u.accel_fresh) {
    a.add(kNavU, kNavBax, -1.0);
    a.add(kNavV, kNavBay, -1.0);
    a.add(kNavW, kNavBaz, -1.0);
  }
  // P+ = F P F' + Q dt, exactly: P + dt (GP + PG') + dt^2 G P G'.
  const NavStateMat ap = a.times(p);
  const NavStateMat apa = a.times(ap.transpose());
  p += dt_s * (ap + ap.transpose()) + (dt_s * dt_s) * apa;
  const double qa = u.accel_fresh
                        ? accel_noise_m_s2_rt_hz_ * accel_noise_m_s2_rt_hz_
                        : accel_missing_noise_m_s2_rt_hz_ * accel_missing_noise_m_s2_rt_hz_;
  const double qp = position_noise_m_rt_s_ * position_noise_m_rt_s_;
  const double qg = gyro_noise_rad_s_rt_hz_ * gyro_noise_rad_s_rt_hz_;
  const double qba = accel_bias_noise_m_s3_rt_hz_ * accel_bias_noise_m_s3_rt_hz_;
  const double qbr = gyro_bias_noise_rad_s2_rt_hz_ * gyro_bias_noise_rad_s2_rt_hz_;
  p(kNavX, kNavX) += qp * dt_s;
  p(kNavY, kNavY) += qp * dt_s;
  p(kNavZ, kNavZ) += qp * dt_s;
  p(kNavPsi, kNavPsi) += qg * dt_s;
  p(kNavU, kNavU) += (qa + qg * vv * vv) * dt_s;
  p(kNavV, kNavV) += (qa + qg * uu * uu) * dt_s;
  p(kNavW, kNavW) += qa * dt_s;
  for (Eigen::Index i = kNavBax; i <= kNavBaz; ++i) {
    p(i, i) += qba * dt_s;
  }
  p(kNavBr, kNavBr) += qbr * dt_s;
}

void NavPrediction::propagate_cov_through(const NavImuRing& imu, NavStateMat& p, NavStateVec s,
                                          TimeNs t0_ns, TimeNs t1_ns) const {
  if (t1_ns <= t0_ns) {
    return;
  }
  // Equal sub-steps of at most cov_step_ns_, each with the Jacobian at its start (the scratch
  // mean s carried along) and the input there.
  const TimeNs span_ns = t1_ns - t0_ns;
  const TimeNs n = (span_ns + cov_step_ns_ - 1) / cov_step_ns_;
  TimeNs t = t0_ns;
  for (TimeNs k = 1; k <= n; ++k) {
    const TimeNs t_next = t0_ns + span_ns * k / n;
    propagate_cov(p, s, input_at(imu, t), ns_to_s(t_next - t));
    if (k < n) {
      propagate_mean(imu, s, t, t_next);
    }
    t = t_next;
  }
  p = 0.5 * (p + p.transpose()).eval();
}

bool nav_numerically_sound(const NavStateVec& s, const NavStateMat& p) {
  if (!s.allFinite() || !p.allFinite()) {
    return false;
  }
  NavStateVec d;
  for (Eigen::Index i = 0; i < kNavStates; ++i) {
    if (!(p(i, i) > 0.0)) {
      return false;
    }
    d(i) = 1.0 / std::sqrt(p(i, i));
  }
  // The correlation matrix of a PSD P has eigenvalues in [0, n]; 1e-9 allows rounding.
  NavStateMat c = d.asDiagonal() * p * d.asDiagonal();
  c.diagonal().array() += 1e-9;
  const Eigen::LLT<NavStateMat> llt(c);
  return llt.info() == Eigen::Success;
}

}  // namespace auv::firmware
