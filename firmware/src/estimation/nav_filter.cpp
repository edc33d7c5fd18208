#include "auv/firmware/estimation/nav_filter.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <initializer_list>

#include "auv/control/kinematics.hpp"

namespace auv::firmware {
namespace {

using hal::ms_to_ns;
using hal::ns_to_s;

using control::wrap_pi;  // (-pi, pi], the project's one convention

constexpr std::size_t idx(NavAid a) {
  return static_cast<std::size_t>(a);
}

bool positive(double v) {
  return std::isfinite(v) && v > 0.0;
}
bool non_negative(double v) {
  return std::isfinite(v) && v >= 0.0;
}

/// The period, the horizon, the rates and the rings (nav_config_error's first checks).
std::string_view horizon_error(const NavFilterConfig& c, double period_s) {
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
  return {};
}

/// The process and measurement noises.
std::string_view noise_error(const NavFilterConfig& c) {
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
  return {};
}

/// The innovation gates and the consistency tests.
std::string_view gate_error(const NavFilterConfig& c) {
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
  return {};
}

/// The initial sigmas, the health limits, the aid timeouts and the fix blend.
std::string_view limit_error(const NavFilterConfig& c) {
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
  for (const std::string_view e :
       {horizon_error(c, period_s), noise_error(c), gate_error(c), limit_error(c)}) {
    if (!e.empty()) {
      return e;
    }
  }
  return {};
}

NavFilter::NavFilter(const NavFilterConfig& cfg, double period_s)
    : cfg_(cfg),
      period_s_(period_s),
      delay_ns_(ms_to_ns(cfg.fusion_delay_ms)),
      imu_timeout_ns_(ms_to_ns(cfg.imu_timeout_ms)),
      prediction_(cfg),
      output_(cfg, period_s),
      blend_(cfg.fix_blend_time_s) {}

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

bool NavFilter::accel_only_newest() const {
  const NavImuRing::Entry& newest = imu_.newest();
  return newest.value.has_accel && !newest.value.has_gyro && accel_undo_.armed &&
         accel_undo_.created && accel_undo_.t_ns == newest.t_ns;
}

NavImuSample* NavFilter::imu_slot(TimeNs t_ns, TimeNs now_ns, bool finite, bool gyro) {
  if (!admit_imu(t_ns, now_ns, finite)) {
    return nullptr;
  }
  if (!imu_.empty()) {
    NavImuRing::Entry& newest = imu_.newest();
    const bool missing_half = gyro ? !newest.value.has_gyro : !newest.value.has_accel;
    if (t_ns == newest.t_ns && missing_half) {
      return &newest.value;  // the other half of the same AHRS instant
    }
    if (gyro && t_ns < newest.t_ns && accel_only_newest() && !imu_.full() &&
        (imu_.size() < 2 || imu_.from_newest(1).t_ns < t_ns)) {
      // The AHRS sends its halves as pairs: an accelerometer instant alone ahead of this gyro
      // sample may be a stray the link has yet to find out (withdraw_accel). The gyro sample
      // goes before it, so that its withdrawal costs the sender's sample nothing.
      const NavImuRing::Entry ahead = newest;
      imu_.pop_newest();
      NavImuSample s = imu_.empty() ? NavImuSample{} : imu_.newest().value;
      s.has_gyro = false;
      s.has_accel = false;
      imu_.push(t_ns, s);
      imu_.push(ahead.t_ns, ahead.value);
      return &imu_.from_oldest(imu_.size() - 2).value;
    }
    if (t_ns <= newest.t_ns) {
      ++counters_.imu_rejected;
      return nullptr;
    }
  }
  if (imu_.full()) {
    ++counters_.imu_overflow;
    return nullptr;
  }
  // A new instant holds the newest one's values (the other half until it comes).
  NavImuSample s = imu_.empty() ? NavImuSample{} : imu_.newest().value;
  s.has_gyro = false;
  s.has_accel = false;
  imu_.push(t_ns, s);
  return &imu_.newest().value;
}

bool NavFilter::on_gyro(TimeNs t_ns, double yaw_rate_rad_s, TimeNs now_ns) {
  NavImuSample* s = imu_slot(t_ns, now_ns, std::isfinite(yaw_rate_rad_s), true);
  if (s == nullptr) {
    return false;
  }
  s->r_rad_s = yaw_rate_rad_s;
  s->has_gyro = true;
  ++counters_.imu_samples;
  return true;
}

bool NavFilter::on_accel(TimeNs t_ns, const Eigen::Vector3d& accel_m_s2, TimeNs now_ns) {
  const bool completes = !imu_.empty() && imu_.newest().t_ns == t_ns;
  const NavImuSample before = completes ? imu_.newest().value : NavImuSample{};
  NavImuSample* s = imu_slot(t_ns, now_ns, accel_m_s2.allFinite(), false);
  if (s == nullptr) {
    return false;
  }
  accel_undo_ = AccelUndo{true, !completes, t_ns, before, last_accel_ns_, any_accel_};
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
  MeasQueue& q = meas_[a];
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
  if (q.any && t_ns <= q.last_t_ns) {
    ++counters_.rejected_order[a];
    return false;
  }
  if (q.ring.full()) {
    ++counters_.overflow[a];
    return false;
  }
  q.ring.push(t_ns, z);
  q.before_any = q.any;
  q.before_last_t_ns = q.last_t_ns;
  q.any = true;
  q.last_t_ns = t_ns;
  return true;
}

bool NavFilter::withdraw(NavAid aid, TimeNs t_ns) {
  MeasQueue& q = meas_[idx(aid)];
  if (q.ring.empty() || !q.any || q.last_t_ns != t_ns || q.ring.newest().t_ns != t_ns) {
    return false;  // fused already (or never taken)
  }
  q.ring.pop_newest();
  q.any = q.before_any;
  q.last_t_ns = q.before_last_t_ns;
  q.before_any = false;  // one level: a second withdraw finds t_ns no longer the newest
  ++counters_.withdrawn[idx(aid)];
  return true;
}

bool NavFilter::withdraw_accel(TimeNs t_ns) {
  AccelUndo& u = accel_undo_;
  if (!u.armed || u.t_ns != t_ns || imu_.empty() || imu_.newest().t_ns != t_ns ||
      !imu_.newest().value.has_accel) {
    return false;  // integrated past, replaced, or never taken
  }
  if (u.created && !imu_.newest().value.has_gyro) {
    imu_.pop_newest();
  } else {
    NavImuSample& s = imu_.newest().value;
    s.accel = u.before.accel;
    s.accel_t_ns = u.before.accel_t_ns;
    s.has_accel = u.before.has_accel;
    s.any_accel = u.before.any_accel;
  }
  last_accel_ns_ = u.last_accel_ns;
  any_accel_ = u.any_accel;
  u.armed = false;
  ++counters_.accel_withdrawn;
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
// Prediction (nav_prediction.hpp)
// ---------------------------------------------------------------------------------------------

void NavFilter::predict_horizon_to(TimeNs t_ns) {
  if (t_ns <= t_h_ns_) {
    return;
  }
  prediction_.propagate_cov_through(imu_, p_, s_, t_h_ns_, t_ns);
  prediction_.propagate_mean(imu_, s_, t_h_ns_, t_ns);
  s_(kNavPsi) = wrap_pi(s_(kNavPsi));
  t_h_ns_ = t_ns;
}

Eigen::Vector3d NavFilter::dvl_window_offset(TimeNs t_ns) const {
  return nav_dvl_window_offset(prediction_, imu_, s_, t_ns, cfg_.dvl_window_ms);
}

// ---------------------------------------------------------------------------------------------
// Fusion (the models and the update: nav_fusion.hpp) and the innovation monitor
// ---------------------------------------------------------------------------------------------

bool NavFilter::gross_test(NavAid aid, double nis, double gate) {
  if (!(cfg_.gate_gross_factor > 0.0)) {
    return false;
  }
  // NaN counts as gross.
  std::uint32_t& run = gross_run_[idx(aid)];
  run = !(nis <= gate * cfg_.gate_gross_factor) ? run + 1 : 0;
  if (run < kGrossSamples) {
    return false;
  }
  ++counters_.rejected_gate[idx(aid)];
  mark_inconsistent(aid, false);
  return true;
}

template <int N>
bool NavFilter::update(const NavMeasurement<N>& m, NavAid aid, bool soft) {
  const NavInnovation<N> inn = nav_innovation<N>(p_, m);
  const double nis = inn.nis;
  const double gate = cfg_.gate_nis[N - 1];
  const bool inside = std::isfinite(nis) && nis <= gate;
  if (std::isfinite(nis)) {
    counters_.nis_max[idx(aid)] = std::max(counters_.nis_max[idx(aid)], nis);
  }
  if (gross_test(aid, nis, gate)) {
    return false;
  }
  if (std::isfinite(nis) && drift_test<N>(aid, m.y, inn.s)) {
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
  // for the measurement noise R' = S / a - H P H' (nav_kalman_update).
  nav_kalman_update<N>(s_, p_, m, inn, inside ? 1.0 : gate / nis);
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

bool NavFilter::fuse_model(NavAid aid, const Meas& m) {
  switch (aid) {
    case NavAid::kDvl: {
      // The DVL is the only velocity aid (and without a fix the only horizontal one): a sample
      // above the gate, e.g. a ping-averaged velocity during a thrust transient, is fused
      // softly instead of being dropped until gate_reset_ms (docs/firmware.md).
      const bool accepted =
          update<3>(nav_dvl_measurement(s_, m.value, dvl_window_offset(m.t_ns), cfg_.dvl_noise_m_s),
                    aid, true);
      if (accepted) {
        last_dvl_fused_ns_ = m.t_ns;
        dvl_fused_ = true;
      }
      return accepted;
    }
    case NavAid::kPosition: {
      const NavStateVec before = s_;
      const bool accepted = update<2>(
          nav_position_measurement(s_, m.value.x(), m.value.y(), cfg_.position_noise_m), aid);
      if (accepted) {
        blend_.add(Eigen::Vector2d(s_(kNavX) - before(kNavX), s_(kNavY) - before(kNavY)));
        last_fix_fused_ns_ = m.t_ns;
        fix_fused_ = true;
      }
      return accepted;
    }
    case NavAid::kDepth:
      return update<1>(nav_depth_measurement(s_, m.value.x(), cfg_.depth_noise_m), aid);
    case NavAid::kHeading: {
      const bool accepted =
          update<1>(nav_heading_measurement(s_, m.value.x(), cfg_.heading_noise_rad), aid);
      if (accepted) {
        last_heading_fused_ns_ = m.t_ns;
        heading_fused_ = true;
      }
      return accepted;
    }
  }
  return false;
}

void NavFilter::track_rejections(NavAid aid, TimeNs t_ns, bool accepted) {
  const std::size_t a = idx(aid);
  if (accepted) {
    rejecting_[a] = false;
    last_accept_ns_[a] = t_ns;
    return;
  }
  if (!rejecting_[a]) {
    rejecting_[a] = true;
    first_reject_ns_[a] = t_ns;
  } else if (t_ns - first_reject_ns_[a] >= ms_to_ns(cfg_.gate_reset_ms)) {
    // The step test: the covariance is honest (nav_numerically_sound, sub-stepped), so an aid
    // that disagrees with it for gate_reset_ms is wrong or attacked, not the filter: it is marked
    // and no longer fused (the failsafe or the uncertainty policy takes over; health()).
    rejecting_[a] = false;
    mark_inconsistent(aid, false);
  }
}

void NavFilter::fuse(NavAid aid, const Meas& m) {
  const std::size_t a = idx(aid);
  if (aid_state_[a] == NavAidState::kInconsistent) {
    ++counters_.rejected_inconsistent[a];
    return;
  }
  if (aid == NavAid::kHeading && heading_fused_ &&
      m.t_ns - last_heading_fused_ns_ < ms_to_ns(cfg_.heading_fusion_period_ms)) {
    ++counters_.heading_skipped;
    return;
  }
  track_rejections(aid, m.t_ns, fuse_model(aid, m));
}

// ---------------------------------------------------------------------------------------------
// Step
// ---------------------------------------------------------------------------------------------

void NavFilter::drop_older_than(TimeNs t_ns) {
  for (MeasQueue& q : meas_) {
    q.ring.drop_before(t_ns);
  }
}

std::array<const NavFilter::Meas*, kNavAidCount> NavFilter::latest_at_or_before(
    TimeNs target_ns) const {
  std::array<const Meas*, kNavAidCount> latest{};
  for (std::size_t a = 0; a < kNavAidCount; ++a) {
    latest[a] = meas_[a].ring.newest_at_or_before(target_ns);
  }
  return latest;
}

bool NavFilter::try_initialise(TimeNs target_ns) {
  const std::array<const Meas*, kNavAidCount> latest = latest_at_or_before(target_ns);
  const Meas* pos = latest[idx(NavAid::kPosition)];
  const Meas* dvl = latest[idx(NavAid::kDvl)];
  // Without a fix the filter starts at x, y = 0 once it knows its velocity (a DVL sample):
  // dead reckoning from the start position, the nav frame's horizontal origin.
  const bool can_start = pos != nullptr || dvl != nullptr;
  if (!can_start || latest[idx(NavAid::kDepth)] == nullptr ||
      latest[idx(NavAid::kHeading)] == nullptr || imu_.empty()) {
    // Keep only the newest sample at or before the target of each aid, and the IMU window.
    for (std::size_t a = 0; a < kNavAidCount; ++a) {
      if (latest[a] != nullptr) {
        meas_[a].ring.drop_before(latest[a]->t_ns);
      }
    }
    imu_.keep_from(target_ns);
    return false;
  }
  initialise_from(target_ns, pos, latest[idx(NavAid::kDepth)], latest[idx(NavAid::kHeading)], dvl);
  return true;
}

void NavFilter::initialise_from(TimeNs target_ns, const Meas* pos, const Meas* depth,
                                const Meas* heading, const Meas* dvl) {
  s_.setZero();
  p_.setZero();
  double sp = cfg_.init_position_m;
  if (pos != nullptr) {
    const double age_pos = ns_to_s(target_ns - pos->t_ns);
    s_(kNavX) = pos->value.x();
    s_(kNavY) = pos->value.y();
    sp = std::hypot(cfg_.position_noise_m, cfg_.init_velocity_m_s * age_pos);
    last_fix_fused_ns_ = pos->t_ns;
    fix_fused_ = true;
  } else {
    ++counters_.started_without_fix;
  }
  p_(kNavX, kNavX) = p_(kNavY, kNavY) = sp * sp;
  s_(kNavZ) = depth->value.x();
  const double sz =
      std::hypot(cfg_.depth_noise_m, cfg_.init_velocity_m_s * ns_to_s(target_ns - depth->t_ns));
  p_(kNavZ, kNavZ) = sz * sz;
  s_(kNavPsi) = wrap_pi(heading->value.x());
  p_(kNavPsi, kNavPsi) = cfg_.heading_noise_rad * cfg_.heading_noise_rad + 1e-4;
  const double sv = dvl != nullptr
                        ? std::hypot(cfg_.dvl_noise_m_s, 0.5 * ns_to_s(target_ns - dvl->t_ns))
                        : cfg_.init_velocity_m_s;
  if (dvl != nullptr) {
    s_.segment<3>(kNavU) = dvl->value;
    last_dvl_fused_ns_ = dvl->t_ns;
    dvl_fused_ = true;
  }
  for (Eigen::Index i = kNavU; i <= kNavW; ++i) {
    p_(i, i) = sv * sv;
  }
  for (Eigen::Index i = kNavBax; i <= kNavBaz; ++i) {
    p_(i, i) = cfg_.init_accel_bias_m_s2 * cfg_.init_accel_bias_m_s2;
  }
  p_(kNavBr, kNavBr) = cfg_.init_gyro_bias_rad_s * cfg_.init_gyro_bias_rad_s;
  t_h_ns_ = target_ns;
  blend_.start(target_ns);
  initialised_ = true;
  faulted_ = false;
  // The samples read above are consumed (their slots stay valid until the next push).
  drop_older_than(target_ns + 1);
  last_accept_ns_.fill(target_ns);
  imu_.keep_from(target_ns);
}

NavHealth NavFilter::health(TimeNs now_ns, const NavOutput& out) const {
  if (!initialised_) {
    return faulted_ ? NavHealth::kFault : NavHealth::kMissing;
  }
  const bool imu_alive =
      !imu_.empty() && now_ns - imu_.newest().t_ns <= delay_ns_ + imu_timeout_ns_;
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
      const MeasRing& ring = meas_[a].ring;
      if (!ring.empty() && ring.oldest().t_ns <= best_t) {
        best = a;
        best_t = ring.oldest().t_ns;
      }
    }
    if (best == kNavAidCount) {
      break;
    }
    MeasRing& ring = meas_[best].ring;
    const Meas m = ring.oldest();
    ring.pop_oldest();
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
  if (!nav_numerically_sound(s_, p_)) {
    fault_reset();
    out.health = NavHealth::kFault;
    return out;
  }
  imu_.keep_from(t_h_ns_ - ms_to_ns(0.5 * cfg_.dvl_window_ms));  // the DVL window's first half

  // Output predictor: the horizon state carried to now through the newer inputs.
  if (!output_.predict(prediction_, imu_, s_, p_, t_h_ns_, now_ns, out)) {
    fault_reset();
    out.health = NavHealth::kFault;
    return out;
  }
  // The fix corrections not yet blended in: the output is the state minus the blend offset, so
  // its error covariance gains the offset's outer product (honest about the deliberate lag).
  blend_.advance(now_ns);
  blend_.apply(out);
  out.absolute_position = fix_fused_ && now_ns - last_fix_fused_ns_ <=
                                            ms_to_ns(cfg_.position_aid_timeout_ms) + delay_ns_;
  out.position_sigma_m = std::sqrt(out.covariance(0, 0) + out.covariance(1, 1));
  out.aid_state = aid_state_;
  out.health = health(now_ns, out);
  return out;
}

}  // namespace auv::firmware
