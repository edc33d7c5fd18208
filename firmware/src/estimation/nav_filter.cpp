#include "auv/firmware/estimation/nav_filter.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "auv/control/kinematics.hpp"

namespace auv::firmware {
namespace {

using hal::ms_to_ns;
using hal::ns_to_s;

using control::wrap_pi;  // (-pi, pi], the project's one convention

constexpr std::size_t idx(NavAid a) {
  return static_cast<std::size_t>(a);
}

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

}  // namespace

std::string_view to_string(NavAid aid) {
  switch (aid) {
    case NavAid::kDvl:
      return "dvl";
    case NavAid::kPosition:
      return "position";
    case NavAid::kDepth:
      return "depth";
    case NavAid::kHeading:
      return "heading";
  }
  return "unknown";
}

std::string_view to_string(NavHealth h) {
  switch (h) {
    case NavHealth::kMissing:
      return "missing";
    case NavHealth::kOk:
      return "ok";
    case NavHealth::kDegraded:
      return "degraded";
    case NavHealth::kStale:
      return "stale";
    case NavHealth::kDeadReckoning:
      return "dead_reckoning";
    case NavHealth::kFault:
      return "fault";
  }
  return "unknown";
}

std::string_view to_string(NavAidState s) {
  switch (s) {
    case NavAidState::kOk:
      return "ok";
    case NavAidState::kInconsistent:
      return "inconsistent";
  }
  return "unknown";
}

std::string_view nav_config_error(const NavFilterConfig& c, double period_s) {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  const auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!positive(period_s)) {
    return "loop.period_ms";
  }
  if (!positive(c.fusion_delay_ms) || c.fusion_delay_ms > 2000.0) {
    return "fusion_delay_ms";  // (0, 2000]
  }
  if (!positive(c.imu_max_rate_hz) || c.imu_max_rate_hz > 2000.0) {
    return "imu_max_rate_hz";
  }
  // Every ring holds the fusion window plus one period at the highest rate (nav_ring_samples).
  // The rate is the limit when it would not fit even without a horizon, else the horizon is.
  constexpr auto kRing = static_cast<double>(kNavRingCapacity);
  if (!non_negative(c.dvl_window_ms) || c.dvl_window_ms > 1000.0) {
    return "dvl_window_ms";
  }
  // The IMU ring also keeps half the DVL's window before the horizon (dvl_window_offset).
  if (nav_ring_samples(c.fusion_delay_ms + 0.5 * c.dvl_window_ms, c.imu_max_rate_hz, period_s) >
      kRing) {
    return nav_ring_samples(0.0, c.imu_max_rate_hz, period_s) > kRing ? "imu_max_rate_hz"
                                                                      : "fusion_delay_ms";
  }
  if (!positive(c.imu_timeout_ms) || !non_negative(c.heading_fusion_period_ms)) {
    return !positive(c.imu_timeout_ms) ? "imu_timeout_ms" : "heading_fusion_period_ms";
  }
  const double noises[] = {c.accel_noise_m_s2_rt_hz,       c.accel_missing_noise_m_s2_rt_hz,
                           c.accel_bias_noise_m_s3_rt_hz,  c.gyro_noise_rad_s_rt_hz,
                           c.gyro_bias_noise_rad_s2_rt_hz, c.position_noise_m_rt_s};
  for (const double v : noises) {
    if (!non_negative(v)) {
      return "process noise";
    }
  }
  if (!positive(c.dvl_noise_m_s) || !positive(c.position_noise_m) || !positive(c.depth_noise_m) ||
      !positive(c.heading_noise_rad)) {
    return "measurement noise";
  }
  for (const double g : c.gate_nis) {
    if (!positive(g)) {
      return "gate_nis";
    }
  }
  if (!positive(c.gate_reset_ms)) {
    return "gate_reset_ms";
  }
  if (!non_negative(c.gate_gross_factor)) {
    return "gate_gross_factor";
  }
  if (!non_negative(c.drift_slack) || !non_negative(c.drift_alarm)) {
    return !non_negative(c.drift_slack) ? "drift_slack" : "drift_alarm";
  }
  if (!positive(c.init_position_m) || !positive(c.init_velocity_m_s) ||
      !positive(c.init_accel_bias_m_s2) || !positive(c.init_gyro_bias_rad_s)) {
    return "initial sigma";
  }
  if (!positive(c.position_degraded_m) || !(c.position_stale_m > c.position_degraded_m) ||
      !std::isfinite(c.position_stale_m)) {
    return "position_stale_m";
  }
  if (!positive(c.velocity_degraded_m_s) || !(c.velocity_stale_m_s > c.velocity_degraded_m_s) ||
      !std::isfinite(c.velocity_stale_m_s)) {
    return "velocity_stale_m_s";
  }
  if (!positive(c.dvl_aid_timeout_ms)) {
    return "dvl_aid_timeout_ms";
  }
  if (!positive(c.position_aid_timeout_ms)) {
    return "position_aid_timeout_ms";
  }
  if (!non_negative(c.fix_blend_time_s) || c.fix_blend_time_s > 600.0) {
    return "fix_blend_time_s";
  }
  return {};
}

NavFilter::NavFilter(const NavFilterConfig& cfg, double period_s)
    : cfg_(cfg),
      period_s_(period_s),
      delay_ns_(ms_to_ns(cfg.fusion_delay_ms)),
      imu_timeout_ns_(ms_to_ns(cfg.imu_timeout_ms)),
      cov_step_ns_(ms_to_ns(kCovStepMaxMs)) {}

void NavFilter::reset() {
  const NavCounters counters = counters_;  // the run's totals, across time bases
  *this = NavFilter(cfg_, period_s_);
  counters_ = counters;
}

// ---------------------------------------------------------------------------------------------
// Admission
// ---------------------------------------------------------------------------------------------

bool NavFilter::admit_imu(TimeNs t_ns, TimeNs now_ns, bool finite) {
  if (!finite || t_ns > now_ns || (initialised_ && t_ns < t_h_ns_)) {
    ++counters_.imu_rejected;
    if (finite && t_ns <= now_ns) {
      ++counters_.imu_rejected_late;
    }
    return false;
  }
  return true;
}

NavFilter::ImuSample* NavFilter::imu_slot(TimeNs t_ns, TimeNs now_ns, bool finite, bool gyro) {
  if (!admit_imu(t_ns, now_ns, finite)) {
    return nullptr;
  }
  if (imu_count_ > 0) {
    ImuSample& newest = imu_[(imu_head_ + imu_count_ - 1) % kNavImuCapacity];
    const bool missing_half = gyro ? !newest.has_gyro : !newest.has_accel;
    if (t_ns == newest.t_ns && missing_half) {
      return &newest;  // the other half of the same AHRS instant
    }
    if (t_ns <= newest.t_ns) {
      ++counters_.imu_rejected;
      return nullptr;
    }
  }
  if (imu_count_ == kNavImuCapacity) {
    ++counters_.imu_overflow;
    return nullptr;
  }
  ImuSample& s = imu_[(imu_head_ + imu_count_) % kNavImuCapacity];
  if (imu_count_ > 0) {
    s = imu_[(imu_head_ + imu_count_ - 1) % kNavImuCapacity];  // holds the other half
  }
  s.t_ns = t_ns;
  s.has_gyro = false;
  s.has_accel = false;
  ++imu_count_;
  return &s;
}

bool NavFilter::on_gyro(TimeNs t_ns, double yaw_rate_rad_s, TimeNs now_ns) {
  ImuSample* s = imu_slot(t_ns, now_ns, std::isfinite(yaw_rate_rad_s), true);
  if (s == nullptr) {
    return false;
  }
  s->r_rad_s = yaw_rate_rad_s;
  s->has_gyro = true;
  ++counters_.imu_samples;
  return true;
}

bool NavFilter::on_accel(TimeNs t_ns, const Eigen::Vector3d& accel_m_s2, TimeNs now_ns) {
  ImuSample* s = imu_slot(t_ns, now_ns, accel_m_s2.allFinite(), false);
  if (s == nullptr) {
    return false;
  }
  s->accel = accel_m_s2;
  s->accel_t_ns = t_ns;
  s->has_accel = true;
  s->any_accel = true;
  last_accel_ns_ = t_ns;
  any_accel_ = true;
  return true;
}

bool NavFilter::push_meas(NavAid aid, TimeNs t_ns, const Eigen::Vector3d& z, TimeNs now_ns,
                          bool finite) {
  const std::size_t a = idx(aid);
  MeasRing& ring = meas_[a];
  if (!finite) {
    ++counters_.rejected_invalid[a];
    return false;
  }
  if (t_ns > now_ns) {
    ++counters_.rejected_future[a];
    return false;
  }
  if (initialised_ && t_ns < t_h_ns_) {
    ++counters_.rejected_late[a];
    return false;
  }
  if (ring.any && t_ns <= ring.last_t_ns) {
    ++counters_.rejected_order[a];
    return false;
  }
  if (ring.count == kNavMeasCapacity) {
    ++counters_.overflow[a];
    return false;
  }
  ring.items[(ring.head + ring.count) % kNavMeasCapacity] = Meas{t_ns, z};
  ++ring.count;
  ring.before_any = ring.any;
  ring.before_last_t_ns = ring.last_t_ns;
  ring.any = true;
  ring.last_t_ns = t_ns;
  return true;
}

bool NavFilter::withdraw(NavAid aid, TimeNs t_ns) {
  MeasRing& ring = meas_[idx(aid)];
  if (ring.count == 0 || !ring.any || ring.last_t_ns != t_ns ||
      ring.items[(ring.head + ring.count - 1) % kNavMeasCapacity].t_ns != t_ns) {
    return false;  // fused already (or never taken)
  }
  --ring.count;
  ring.any = ring.before_any;
  ring.last_t_ns = ring.before_last_t_ns;
  ring.before_any = false;  // one level: a second withdraw finds t_ns no longer the newest
  ++counters_.withdrawn[idx(aid)];
  return true;
}

bool NavFilter::on_dvl(TimeNs t_ns, const Eigen::Vector3d& v, TimeNs now_ns) {
  return push_meas(NavAid::kDvl, t_ns, v, now_ns, v.allFinite() && v.norm() < 1e3);
}

bool NavFilter::on_position(TimeNs t_ns, double x_m, double y_m, TimeNs now_ns) {
  const Eigen::Vector3d z(x_m, y_m, 0.0);
  return push_meas(NavAid::kPosition, t_ns, z, now_ns, z.allFinite() && z.norm() < 1e7);
}

bool NavFilter::on_depth(TimeNs t_ns, double depth_m, TimeNs now_ns) {
  return push_meas(NavAid::kDepth, t_ns, Eigen::Vector3d(depth_m, 0.0, 0.0), now_ns,
                   std::isfinite(depth_m) && std::abs(depth_m) < 1e5);
}

bool NavFilter::on_heading(TimeNs t_ns, double heading_rad, TimeNs now_ns) {
  return push_meas(NavAid::kHeading, t_ns, Eigen::Vector3d(heading_rad, 0.0, 0.0), now_ns,
                   std::isfinite(heading_rad) && std::abs(heading_rad) < 1e3);
}

// ---------------------------------------------------------------------------------------------
// Prediction
// ---------------------------------------------------------------------------------------------

NavFilter::Input NavFilter::input_of(const ImuSample& s, TimeNs t_ns) const {
  Input u;
  u.r_rad_s = s.r_rad_s;
  u.accel = s.accel;
  u.accel_fresh = s.any_accel && t_ns - s.accel_t_ns <= imu_timeout_ns_;
  return u;
}

NavFilter::Input NavFilter::interpolate(const ImuSample* a, const ImuSample* b, TimeNs t_ns) const {
  if (a == nullptr && b == nullptr) {
    return Input{};
  }
  if (a == nullptr) {
    return input_of(*b, b->t_ns);
  }
  if (b == nullptr || b->t_ns <= a->t_ns) {
    return input_of(*a, t_ns);
  }
  const double w = std::clamp(ns_to_s(t_ns - a->t_ns) / ns_to_s(b->t_ns - a->t_ns), 0.0, 1.0);
  Input u = input_of(*b, b->t_ns);  // b's acceleration covers (a, b]
  u.r_rad_s = a->r_rad_s + w * (b->r_rad_s - a->r_rad_s);
  return u;
}

NavFilter::Input NavFilter::input_at(TimeNs t_ns) const {
  const ImuSample* prev = nullptr;
  const ImuSample* next = nullptr;
  for (std::size_t k = 0; k < imu_count_; ++k) {
    const ImuSample& s = imu_[(imu_head_ + k) % kNavImuCapacity];
    if (s.t_ns <= t_ns) {
      prev = &s;
    } else {
      next = &s;
      break;
    }
  }
  return interpolate(prev, next, t_ns);
}

void NavFilter::mean_step(NavStateVec& s, double r0_rad_s, double r1_rad_s,
                          const Eigen::Vector3d& accel, bool accel_fresh, double dt) const {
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

void NavFilter::propagate_mean(NavStateVec& s, TimeNs t0_ns, TimeNs t1_ns) const {
  if (t1_ns <= t0_ns) {
    return;
  }
  std::size_t j = 0;
  while (j < imu_count_ && imu_[(imu_head_ + j) % kNavImuCapacity].t_ns <= t0_ns) {
    ++j;
  }
  const ImuSample* prev = j > 0 ? &imu_[(imu_head_ + j - 1) % kNavImuCapacity] : nullptr;
  const ImuSample* next = j < imu_count_ ? &imu_[(imu_head_ + j) % kNavImuCapacity] : nullptr;
  TimeNs ta = t0_ns;
  double ra = interpolate(prev, next, t0_ns).r_rad_s;
  while (ta < t1_ns) {
    // The acceleration of a sample is its mean over the interval that ends at its time: the
    // segment [ta, tb] takes the first sample at or after tb (the newest one beyond the buffer).
    const ImuSample* cover = next != nullptr ? next : prev;
    const bool fresh =
        cover != nullptr && cover->any_accel &&
        (next != nullptr ? next->t_ns : t1_ns) - cover->accel_t_ns <= imu_timeout_ns_;
    const Eigen::Vector3d accel = cover != nullptr ? cover->accel : Eigen::Vector3d::Zero();
    TimeNs tb = t1_ns;
    double rb = 0.0;
    if (next != nullptr && next->t_ns < t1_ns) {
      tb = next->t_ns;
      rb = next->r_rad_s;
      prev = next;
      ++j;
      next = j < imu_count_ ? &imu_[(imu_head_ + j) % kNavImuCapacity] : nullptr;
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

void NavFilter::propagate_cov(NavStateMat& p, const NavStateVec& s, const Input& u,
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
                        ? cfg_.accel_noise_m_s2_rt_hz * cfg_.accel_noise_m_s2_rt_hz
                        : cfg_.accel_missing_noise_m_s2_rt_hz * cfg_.accel_missing_noise_m_s2_rt_hz;
  const double qp = cfg_.position_noise_m_rt_s * cfg_.position_noise_m_rt_s;
  const double qg = cfg_.gyro_noise_rad_s_rt_hz * cfg_.gyro_noise_rad_s_rt_hz;
  const double qba = cfg_.accel_bias_noise_m_s3_rt_hz * cfg_.accel_bias_noise_m_s3_rt_hz;
  const double qbr = cfg_.gyro_bias_noise_rad_s2_rt_hz * cfg_.gyro_bias_noise_rad_s2_rt_hz;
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

void NavFilter::propagate_cov_through(NavStateMat& p, NavStateVec s, TimeNs t0_ns,
                                      TimeNs t1_ns) const {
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
    propagate_cov(p, s, input_at(t), ns_to_s(t_next - t));
    if (k < n) {
      propagate_mean(s, t, t_next);
    }
    t = t_next;
  }
  p = 0.5 * (p + p.transpose()).eval();
}

void NavFilter::predict_horizon_to(TimeNs t_ns) {
  if (t_ns <= t_h_ns_) {
    return;
  }
  propagate_cov_through(p_, s_, t_h_ns_, t_ns);
  propagate_mean(s_, t_h_ns_, t_ns);
  s_(kNavPsi) = wrap_pi(s_(kNavPsi));
  t_h_ns_ = t_ns;
}

// ---------------------------------------------------------------------------------------------
// Fusion
// ---------------------------------------------------------------------------------------------

template <int N>
bool NavFilter::update(const Eigen::Matrix<double, N, 1>& y,
                       const Eigen::Matrix<double, N, kNavStates>& h,
                       const Eigen::Matrix<double, N, N>& r, NavAid aid, bool soft) {
  const Eigen::Matrix<double, kNavStates, N> pht = p_ * h.transpose();
  const Eigen::Matrix<double, N, N> s = h * pht + r;
  const Eigen::Matrix<double, N, N> s_inv = s.inverse();
  const double nis = y.dot(s_inv * y);
  const double gate = cfg_.gate_nis[N - 1];
  const bool inside = std::isfinite(nis) && nis <= gate;
  if (std::isfinite(nis)) {
    counters_.nis_max[idx(aid)] = std::max(counters_.nis_max[idx(aid)], nis);
  }
  if (cfg_.gate_gross_factor > 0.0) {
    // NaN counts as gross.
    std::uint32_t& run = gross_run_[idx(aid)];
    run = !(nis <= gate * cfg_.gate_gross_factor) ? run + 1 : 0;
    if (run >= kGrossSamples) {
      ++counters_.rejected_gate[idx(aid)];
      mark_inconsistent(aid, false);
      return false;
    }
  }
  if (std::isfinite(nis) && drift_test<N>(aid, y, s)) {
    return false;  // marked: not fused
  }
  if (!inside) {
    ++counters_.rejected_gate[idx(aid)];
    if (!soft || !std::isfinite(nis)) {
      return false;
    }
    ++counters_.soft_gated;
  }
  // Soft gate: S scaled by nis / gate, i.e. the gain scaled by a = gate / nis: the optimal gain
  // for the measurement noise R' = S / a - H P H'. Joseph form with that R' (PSD for any gain,
  // equal to P - a K S K' in exact arithmetic).
  const double scale = inside ? 1.0 : gate / nis;
  const Eigen::Matrix<double, kNavStates, N> k = scale * (pht * s_inv);
  const Eigen::Matrix<double, N, N> r_eff = r + (1.0 / scale - 1.0) * s;
  s_ += k * y;
  // (I - K H) P (I - K H)' by associativity, in O(n^2 N): A = P - K (H P), then A - (A H') K'.
  const NavStateMat a = p_ - k * (h * p_);
  p_ = a - (a * h.transpose()) * k.transpose() + k * r_eff * k.transpose();
  p_ = 0.5 * (p_ + p_.transpose()).eval();
  s_(kNavPsi) = wrap_pi(s_(kNavPsi));
  if (!inside) {
    return false;
  }
  ++counters_.fused[idx(aid)];
  return true;
}

template <int N>
bool NavFilter::drift_test(NavAid aid, const Eigen::Matrix<double, N, 1>& y,
                           const Eigen::Matrix<double, N, N>& s) {
  if (!(cfg_.drift_alarm > 0.0)) {
    return false;
  }
  // nu is clamped to the 1-D gate's sigma: one outlier adds at most that, so the alarm needs a
  // run of samples, never one (a step is the step test's; a drift moves the mean for many).
  const double clamp = std::sqrt(cfg_.gate_nis[0]);
  auto& g = cusum_[idx(aid)];
  bool alarm = false;
  for (int i = 0; i < N; ++i) {
    const double nu = std::clamp(y(i) / std::sqrt(s(i, i)), -clamp, clamp);
    if (!std::isfinite(nu)) {
      continue;
    }
    g[static_cast<std::size_t>(i)][0] =
        std::max(0.0, g[static_cast<std::size_t>(i)][0] + nu - cfg_.drift_slack);
    g[static_cast<std::size_t>(i)][1] =
        std::max(0.0, g[static_cast<std::size_t>(i)][1] - nu - cfg_.drift_slack);
    alarm = alarm || !(g[static_cast<std::size_t>(i)][0] <= cfg_.drift_alarm) ||
            !(g[static_cast<std::size_t>(i)][1] <= cfg_.drift_alarm);
  }
  counters_.drift_max[idx(aid)] = std::max(counters_.drift_max[idx(aid)], drift_statistic(aid));
  if (alarm) {
    mark_inconsistent(aid, true);
  }
  return alarm;
}

double NavFilter::drift_statistic(NavAid aid) const {
  double m = 0.0;
  for (const auto& c : cusum_[idx(aid)]) {
    m = std::max({m, c[0], c[1]});
  }
  return m;
}

void NavFilter::mark_inconsistent(NavAid aid, bool drift) {
  const std::size_t a = idx(aid);
  if (aid_state_[a] == NavAidState::kInconsistent) {
    return;
  }
  aid_state_[a] = NavAidState::kInconsistent;
  ++(drift ? counters_.drift_alarms[a] : counters_.step_alarms[a]);
}

void NavFilter::blend_fix(const NavStateVec& before) {
  if (cfg_.fix_blend_time_s > 0.0) {
    blend_m_.x() += s_(kNavX) - before(kNavX);
    blend_m_.y() += s_(kNavY) - before(kNavY);
  }
}

void NavFilter::advance_blend(TimeNs now_ns) {
  if (now_ns <= blend_ns_) {
    return;
  }
  const double dt_s = ns_to_s(now_ns - blend_ns_);
  blend_ns_ = now_ns;
  if (!(cfg_.fix_blend_time_s > 0.0)) {
    blend_m_.setZero();
    blend_rate_m_s_.setZero();
    return;
  }
  // Exact critically damped decay, w = 1 / fix_blend_time_s: from (c0, c0') after t,
  //   c = (c0 + (c0' + w c0) t) e^-wt,   c' = (c0' - w (c0' + w c0) t) e^-wt.
  const double w = 1.0 / cfg_.fix_blend_time_s;
  const double e = std::exp(-w * dt_s);
  const Eigen::Vector2d a = blend_rate_m_s_ + w * blend_m_;
  blend_m_ = (blend_m_ + a * dt_s) * e;
  blend_rate_m_s_ = (blend_rate_m_s_ - w * a * dt_s) * e;
  if (blend_m_.norm() < 1e-9 && blend_rate_m_s_.norm() < 1e-9) {
    blend_m_.setZero();
    blend_rate_m_s_.setZero();
  }
}

Eigen::Vector3d NavFilter::dvl_window_offset(TimeNs t_ns) const {
  const double window_s = cfg_.dvl_window_ms * 1e-3;
  if (!(window_s > 0.0)) {
    return Eigen::Vector3d::Zero();
  }
  constexpr int kDvlWindowSteps = 5;
  const double dt = 0.5 * window_s / kDvlWindowSteps;
  const Eigen::Vector3d v0 = s_.segment<3>(kNavU);
  const auto vdot = [&](const Eigen::Vector3d& v, TimeNs t) {
    const Input u = input_at(t);
    const double r = u.r_rad_s - s_(kNavBr);
    const Eigen::Vector3d acc =
        u.accel_fresh ? Eigen::Vector3d(u.accel - s_.segment<3>(kNavBax)) : Eigen::Vector3d::Zero();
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

void NavFilter::fuse(NavAid aid, const Meas& m) {
  const std::size_t a = idx(aid);
  if (aid_state_[a] == NavAidState::kInconsistent) {
    ++counters_.rejected_inconsistent[a];
    return;
  }
  bool accepted = false;
  switch (aid) {
    case NavAid::kDvl: {
      Eigen::Matrix<double, 3, kNavStates> h = Eigen::Matrix<double, 3, kNavStates>::Zero();
      h(0, kNavU) = h(1, kNavV) = h(2, kNavW) = 1.0;
      const Eigen::Vector3d y = m.z - (s_.segment<3>(kNavU) + dvl_window_offset(m.t_ns));
      const double var = cfg_.dvl_noise_m_s * cfg_.dvl_noise_m_s;
      // The DVL is the only velocity aid (and without a fix the only horizontal one): a sample
      // above the gate, e.g. a ping-averaged velocity during a thrust transient, is fused
      // softly instead of being dropped until gate_reset_ms (docs/firmware.md).
      accepted = update<3>(y, h, Eigen::Matrix3d::Identity() * var, aid, true);
      if (accepted) {
        last_dvl_fused_ns_ = m.t_ns;
        dvl_fused_ = true;
      }
      break;
    }
    case NavAid::kPosition: {
      Eigen::Matrix<double, 2, kNavStates> h = Eigen::Matrix<double, 2, kNavStates>::Zero();
      h(0, kNavX) = h(1, kNavY) = 1.0;
      const Eigen::Vector2d y(m.z.x() - s_(kNavX), m.z.y() - s_(kNavY));
      const double var = cfg_.position_noise_m * cfg_.position_noise_m;
      const NavStateVec before = s_;
      accepted = update<2>(y, h, Eigen::Matrix2d::Identity() * var, aid);
      if (accepted) {
        blend_fix(before);
        last_fix_fused_ns_ = m.t_ns;
        fix_fused_ = true;
      }
      break;
    }
    case NavAid::kDepth: {
      Eigen::Matrix<double, 1, kNavStates> h = Eigen::Matrix<double, 1, kNavStates>::Zero();
      h(0, kNavZ) = 1.0;
      const Eigen::Matrix<double, 1, 1> y(m.z.x() - s_(kNavZ));
      const Eigen::Matrix<double, 1, 1> r(cfg_.depth_noise_m * cfg_.depth_noise_m);
      accepted = update<1>(y, h, r, aid);
      break;
    }
    case NavAid::kHeading: {
      if (heading_fused_ &&
          m.t_ns - last_heading_fused_ns_ < ms_to_ns(cfg_.heading_fusion_period_ms)) {
        ++counters_.heading_skipped;
        return;
      }
      Eigen::Matrix<double, 1, kNavStates> h = Eigen::Matrix<double, 1, kNavStates>::Zero();
      h(0, kNavPsi) = 1.0;
      const Eigen::Matrix<double, 1, 1> y(wrap_pi(m.z.x() - s_(kNavPsi)));
      const Eigen::Matrix<double, 1, 1> r(cfg_.heading_noise_rad * cfg_.heading_noise_rad);
      accepted = update<1>(y, h, r, aid);
      if (accepted) {
        last_heading_fused_ns_ = m.t_ns;
        heading_fused_ = true;
      }
      break;
    }
  }
  if (accepted) {
    rejecting_[a] = false;
    last_accept_ns_[a] = m.t_ns;
    return;
  }
  if (!rejecting_[a]) {
    rejecting_[a] = true;
    first_reject_ns_[a] = m.t_ns;
  } else if (m.t_ns - first_reject_ns_[a] >= ms_to_ns(cfg_.gate_reset_ms)) {
    // The step test: the covariance is honest (numerically_sound, sub-stepped), so an aid that
    // disagrees with it for gate_reset_ms is wrong or attacked, not the filter: it is marked
    // and no longer fused (the failsafe or the uncertainty policy takes over; health()).
    rejecting_[a] = false;
    mark_inconsistent(aid, false);
  }
}

// ---------------------------------------------------------------------------------------------
// Step
// ---------------------------------------------------------------------------------------------

void NavFilter::trim_imu(TimeNs keep_from_ns) {
  // Keep the newest sample at or before keep_from_ns: the input there is interpolated from it.
  while (imu_count_ >= 2 && imu_[(imu_head_ + 1) % kNavImuCapacity].t_ns <= keep_from_ns) {
    imu_head_ = (imu_head_ + 1) % kNavImuCapacity;
    --imu_count_;
  }
}

void NavFilter::drop_older_than(TimeNs t_ns) {
  for (MeasRing& ring : meas_) {
    while (ring.count > 0 && ring.items[ring.head].t_ns < t_ns) {
      ring.head = (ring.head + 1) % kNavMeasCapacity;
      --ring.count;
    }
  }
}

bool NavFilter::try_initialise(TimeNs target_ns) {
  // The latest sample at or before the target of each aid.
  std::array<const Meas*, kNavAidCount> latest{};
  for (std::size_t a = 0; a < kNavAidCount; ++a) {
    const MeasRing& ring = meas_[a];
    for (std::size_t k = 0; k < ring.count; ++k) {
      const Meas& m = ring.items[(ring.head + k) % kNavMeasCapacity];
      if (m.t_ns <= target_ns) {
        latest[a] = &m;
      }
    }
  }
  const Meas* pos = latest[idx(NavAid::kPosition)];
  const Meas* depth = latest[idx(NavAid::kDepth)];
  const Meas* heading = latest[idx(NavAid::kHeading)];
  const Meas* dvl = latest[idx(NavAid::kDvl)];
  // Without a fix the filter starts at x, y = 0 once it knows its velocity (a DVL sample):
  // dead reckoning from the start position, the nav frame's horizontal origin.
  const bool start_without_fix = pos == nullptr && dvl != nullptr;
  if ((pos == nullptr && !start_without_fix) || depth == nullptr || heading == nullptr ||
      imu_count_ == 0) {
    // Keep only the newest sample at or before the target of each aid, and the IMU window.
    for (std::size_t a = 0; a < kNavAidCount; ++a) {
      if (latest[a] != nullptr) {
        const TimeNs keep = latest[a]->t_ns;
        MeasRing& ring = meas_[a];
        while (ring.count > 0 && ring.items[ring.head].t_ns < keep) {
          ring.head = (ring.head + 1) % kNavMeasCapacity;
          --ring.count;
        }
      }
    }
    trim_imu(target_ns);
    return false;
  }
  s_.setZero();
  p_.setZero();
  double sp = cfg_.init_position_m;
  if (pos != nullptr) {
    const double age_pos = ns_to_s(target_ns - pos->t_ns);
    s_(kNavX) = pos->z.x();
    s_(kNavY) = pos->z.y();
    sp = std::hypot(cfg_.position_noise_m, cfg_.init_velocity_m_s * age_pos);
    last_fix_fused_ns_ = pos->t_ns;
    fix_fused_ = true;
  } else {
    ++counters_.started_without_fix;
  }
  p_(kNavX, kNavX) = p_(kNavY, kNavY) = sp * sp;
  s_(kNavZ) = depth->z.x();
  const double sz =
      std::hypot(cfg_.depth_noise_m, cfg_.init_velocity_m_s * ns_to_s(target_ns - depth->t_ns));
  p_(kNavZ, kNavZ) = sz * sz;
  s_(kNavPsi) = wrap_pi(heading->z.x());
  p_(kNavPsi, kNavPsi) = cfg_.heading_noise_rad * cfg_.heading_noise_rad + 1e-4;
  const double sv = dvl != nullptr
                        ? std::hypot(cfg_.dvl_noise_m_s, 0.5 * ns_to_s(target_ns - dvl->t_ns))
                        : cfg_.init_velocity_m_s;
  if (dvl != nullptr) {
    s_.segment<3>(kNavU) = dvl->z;
  }
  for (Eigen::Index i = kNavU; i <= kNavW; ++i) {
    p_(i, i) = sv * sv;
  }
  for (Eigen::Index i = kNavBax; i <= kNavBaz; ++i) {
    p_(i, i) = cfg_.init_accel_bias_m_s2 * cfg_.init_accel_bias_m_s2;
  }
  p_(kNavBr, kNavBr) = cfg_.init_gyro_bias_rad_s * cfg_.init_gyro_bias_rad_s;
  t_h_ns_ = target_ns;
  blend_ns_ = target_ns;
  initialised_ = true;
  faulted_ = false;
  drop_older_than(target_ns + 1);
  last_accept_ns_.fill(target_ns);
  if (dvl != nullptr) {
    last_dvl_fused_ns_ = dvl->t_ns;
    dvl_fused_ = true;
  }
  trim_imu(target_ns);
  return true;
}

NavHealth NavFilter::health(TimeNs now_ns, const NavOutput& out) const {
  if (!initialised_) {
    return faulted_ ? NavHealth::kFault : NavHealth::kMissing;
  }
  const bool imu_alive =
      imu_count_ > 0 && now_ns - imu_[(imu_head_ + imu_count_ - 1) % kNavImuCapacity].t_ns <=
                            delay_ns_ + imu_timeout_ns_;
  // A marked DVL, depth or heading leaves its states to the IMU alone (an accelerometer or gyro
  // that is itself wrong would go unchecked): not usable. Every sigma comparison is written so
  // that NaN is unhealthy.
  const bool aid_marked = aid_state_[idx(NavAid::kDvl)] != NavAidState::kOk ||
                          aid_state_[idx(NavAid::kDepth)] != NavAidState::kOk ||
                          aid_state_[idx(NavAid::kHeading)] != NavAidState::kOk;
  if (!imu_alive || aid_marked || !out.estimate.pose.allFinite() ||
      !out.estimate.body_vel.allFinite() || !(out.position_sigma_m <= cfg_.position_stale_m) ||
      !(out.velocity_sigma_m_s <= cfg_.velocity_stale_m_s)) {
    return NavHealth::kStale;
  }
  const bool accel_fresh = any_accel_ && now_ns - last_accel_ns_ <= delay_ns_ + imu_timeout_ns_;
  const bool dvl_fresh =
      dvl_fused_ && now_ns - last_dvl_fused_ns_ <= ms_to_ns(cfg_.dvl_aid_timeout_ms) + delay_ns_;
  if (!accel_fresh || !dvl_fresh || !(out.position_sigma_m <= cfg_.position_degraded_m) ||
      !(out.velocity_sigma_m_s <= cfg_.velocity_degraded_m_s)) {
    return NavHealth::kDegraded;
  }
  return out.absolute_position ? NavHealth::kOk : NavHealth::kDeadReckoning;
}

bool NavFilter::numerically_sound(const NavStateVec& s, const NavStateMat& p) {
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

void NavFilter::fault_reset() {
  NavCounters counters = counters_;
  *this = NavFilter(cfg_, period_s_);
  ++counters.numeric_resets;
  counters_ = counters;
  faulted_ = true;
}

void NavFilter::fuse_to(TimeNs target) {
  for (;;) {
    std::size_t best = kNavAidCount;
    TimeNs best_t = target;
    for (std::size_t a = 0; a < kNavAidCount; ++a) {
      const MeasRing& ring = meas_[a];
      if (ring.count > 0 && ring.items[ring.head].t_ns <= best_t) {
        best = a;
        best_t = ring.items[ring.head].t_ns;
      }
    }
    if (best == kNavAidCount) {
      break;
    }
    MeasRing& ring = meas_[best];
    const Meas m = ring.items[ring.head];
    ring.head = (ring.head + 1) % kNavMeasCapacity;
    --ring.count;
    if (best == idx(NavAid::kHeading) && heading_fused_ &&
        m.t_ns - last_heading_fused_ns_ < ms_to_ns(cfg_.heading_fusion_period_ms)) {
      ++counters_.heading_skipped;  // decimated before any prediction work
      continue;
    }
    predict_horizon_to(m.t_ns);
    fuse(static_cast<NavAid>(best), m);
  }
  predict_horizon_to(target);
}

void NavFilter::settle(TimeNs now_ns, TimeNs period_ns, TimeNs t_prev, TimeNs t_settled,
                       NavOutput& out) const {
  if (imu_count_ > 0 && t_settled >= t_h_ns_ && t_prev == now_ns - period_ns &&
      imu_[(imu_head_ + imu_count_ - 1) % kNavImuCapacity].t_ns >= t_prev) {
    // The period before last, fully measured: its start, then on to its end (= t_prev).
    NavStateVec s_start = s_;
    propagate_mean(s_start, t_h_ns_, t_settled);
    NavStateVec s_end = s_start;
    propagate_mean(s_end, t_settled, t_prev);
    const Input u_start = input_at(t_settled);
    const Input u_end = input_at(t_prev);
    const double span_s = ns_to_s(t_prev - t_settled);
    out.settled_body_acc.head<3>() = (s_end.segment<3>(kNavU) - s_start.segment<3>(kNavU)) / span_s;
    out.settled_body_acc(3) = (u_end.r_rad_s - u_start.r_rad_s) / span_s;
    out.settled_body_vel << s_end.segment<3>(kNavU), u_end.r_rad_s - s_end(kNavBr);
    out.has_settled_acc = out.settled_body_acc.allFinite() && out.settled_body_vel.allFinite();
  }
}

void NavFilter::extrapolate_ahrs(TimeNs now_ns, control::StateEstimate& e,
                                 double& r_extrapolation_var,
                                 Eigen::Vector3d& v_extrapolation_var) const {
  if (imu_count_ > 0 && e.has_body_acc) {
    const ImuSample& newest = imu_[(imu_head_ + imu_count_ - 1) % kNavImuCapacity];
    const double age_s = std::clamp(ns_to_s(now_ns - newest.t_ns), 0.0, ns_to_s(imu_timeout_ns_));
    const double step = e.body_acc(3) * age_s;
    e.body_vel(3) += step;
    r_extrapolation_var = step * step / 3.0;
    if (imu_count_ >= 2) {
      const ImuSample& before = imu_[(imu_head_ + imu_count_ - 2) % kNavImuCapacity];
      const Eigen::Vector3d dv = (newest.accel - before.accel) * age_s;
      v_extrapolation_var = dv.cwiseAbs2() / 3.0;
    }
  }
}

void NavFilter::output_covariance(const NavStateMat& p_now, double r_extrapolation_var,
                                  const Eigen::Vector3d& v_extrapolation_var,
                                  NavOutput& out) const {
  // Covariance of [x y z psi u v w r], with r = r_m - b_r.
  out.covariance.topLeftCorner<7, 7>() = p_now.topLeftCorner<7, 7>();
  out.covariance.block<7, 1>(0, 7) = -p_now.block<7, 1>(0, kNavBr);
  out.covariance.block<1, 7>(7, 0) = -p_now.block<1, 7>(kNavBr, 0);
  double gyro_var = 0.0;
  if (imu_count_ >= 2) {
    const TimeNs span =
        imu_[(imu_head_ + imu_count_ - 1) % kNavImuCapacity].t_ns - imu_[imu_head_].t_ns;
    const double rate_hz = static_cast<double>(imu_count_ - 1) / std::max(ns_to_s(span), 1e-6);
    gyro_var = cfg_.gyro_noise_rad_s_rt_hz * cfg_.gyro_noise_rad_s_rt_hz * rate_hz;
  }
  out.covariance(7, 7) = p_now(kNavBr, kNavBr) + gyro_var + r_extrapolation_var;
  for (Eigen::Index i = 0; i < 3; ++i) {
    out.covariance(4 + i, 4 + i) += v_extrapolation_var(i);
  }
}

NavOutput NavFilter::step(TimeNs now_ns) {
  NavOutput out;
  const TimeNs target = now_ns - delay_ns_;
  if (!initialised_ && !try_initialise(target)) {
    out.health = faulted_ ? NavHealth::kFault : NavHealth::kMissing;
    return out;
  }
  if (target > t_h_ns_) {
    fuse_to(target);
  }
  if (!numerically_sound(s_, p_)) {
    fault_reset();
    out.health = NavHealth::kFault;
    return out;
  }
  trim_imu(t_h_ns_ - ms_to_ns(0.5 * cfg_.dvl_window_ms));  // the DVL window's first half

  // Output predictor: the horizon state carried to now through the newer inputs.
  // The mean d xi2/dt over the period ending now comes from the same propagation (no fusion
  // jump inside it): the state at the period's start, then on to now.
  const TimeNs period_ns = static_cast<TimeNs>(std::llround(period_s_ * 1e9));
  const TimeNs t_prev = std::max(now_ns - period_ns, t_h_ns_);
  NavStateVec s_prev = s_;
  propagate_mean(s_prev, t_h_ns_, t_prev);
  const TimeNs t_settled = now_ns - 2 * period_ns;
  settle(now_ns, period_ns, t_prev, t_settled, out);
  NavStateVec s_now = s_prev;
  propagate_mean(s_now, t_prev, now_ns);
  NavStateMat p_now = p_;
  propagate_cov_through(p_now, s_, t_h_ns_, now_ns);
  if (!numerically_sound(s_now, p_now)) {
    fault_reset();
    out.health = NavHealth::kFault;
    return out;
  }

  const Input u_now = input_at(now_ns);
  control::StateEstimate& e = out.estimate;
  e.pose << s_now(kNavX), s_now(kNavY), s_now(kNavZ), wrap_pi(s_now(kNavPsi));
  e.body_vel << s_now(kNavU), s_now(kNavV), s_now(kNavW), u_now.r_rad_s - s_now(kNavBr);

  if (now_ns > t_prev) {
    const double span_s = ns_to_s(now_ns - t_prev);
    const Input u_prev = input_at(t_prev);
    e.body_acc.head<3>() = (s_now.segment<3>(kNavU) - s_prev.segment<3>(kNavU)) / span_s;
    e.body_acc(3) = (u_now.r_rad_s - u_prev.r_rad_s) / span_s;
    e.has_body_acc = e.body_acc.allFinite();
  }
  // The newest AHRS sample is up to one AHRS period plus its latency old. The yaw rate is
  // carried to now with the period's mean yaw acceleration; the acceleration is held from the
  // newest sample. Both extrapolations are uncertain by about the change they could miss: a
  // third of the yaw-rate step's square, and for u, v, w the newest sample-to-sample change of
  // the acceleration times the age, squared, over three (a slower AHRS extrapolates further:
  // measured NEES in bounds on 65 % of steps at 50 Hz without this term).
  double r_extrapolation_var = 0.0;
  Eigen::Vector3d v_extrapolation_var = Eigen::Vector3d::Zero();
  extrapolate_ahrs(now_ns, e, r_extrapolation_var, v_extrapolation_var);

  output_covariance(p_now, r_extrapolation_var, v_extrapolation_var, out);
  // The fix corrections not yet blended in: the output is the state minus the blend offset, so
  // its error covariance gains the offset's outer product (honest about the deliberate lag).
  advance_blend(now_ns);
  e.pose(control::kDofX) -= blend_m_.x();
  e.pose(control::kDofY) -= blend_m_.y();
  out.covariance.topLeftCorner<2, 2>() += blend_m_ * blend_m_.transpose();
  out.fix_blend_m = blend_m_;
  out.absolute_position = fix_fused_ && now_ns - last_fix_fused_ns_ <=
                                            ms_to_ns(cfg_.position_aid_timeout_ms) + delay_ns_;
  out.position_sigma_m = std::sqrt(out.covariance(0, 0) + out.covariance(1, 1));
  out.velocity_sigma_m_s =
      std::sqrt(p_now(kNavU, kNavU) + p_now(kNavV, kNavV) + p_now(kNavW, kNavW));
  out.aid_state = aid_state_;
  out.health = health(now_ns, out);
  return out;
}

}  // namespace auv::firmware
