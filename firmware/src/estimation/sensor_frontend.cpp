#include "auv/firmware/estimation/sensor_frontend.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "auv/control/model.hpp"
#include "auv/hal/time.hpp"

namespace auv::firmware {
namespace {

constexpr std::size_t idx(SensorId id) {
  return static_cast<std::size_t>(id);
}

using hal::ns_to_s;

}  // namespace

std::string_view to_string(SensorId id) {
  switch (id) {
    case SensorId::kDvl:
      return "dvl";
    case SensorId::kPosition:
      return "position";
    case SensorId::kDepth:
      return "depth";
    case SensorId::kAhrs:
      return "ahrs";
  }
  return "unknown";
}

std::string_view to_string(SensorStatus status) {
  switch (status) {
    case SensorStatus::kMissing:
      return "missing";
    case SensorStatus::kOk:
      return "ok";
    case SensorStatus::kDegraded:
      return "degraded";
    case SensorStatus::kStale:
      return "stale";
  }
  return "unknown";
}

std::string_view to_string(VelocityPolicy policy) {
  switch (policy) {
    case VelocityPolicy::kHold:
      return "hold";
    case VelocityPolicy::kModel:
      return "model";
    case VelocityPolicy::kFilter:
      return "filter";
  }
  return "unknown";
}

bool parse_velocity_policy(std::string_view name, VelocityPolicy& out) {
  if (name == "hold") {
    out = VelocityPolicy::kHold;
    return true;
  }
  if (name == "model") {
    out = VelocityPolicy::kModel;
    return true;
  }
  if (name == "filter") {
    out = VelocityPolicy::kFilter;
    return true;
  }
  return false;
}

SensorFrontEnd::SensorFrontEnd(const FrontEndConfig& cfg)
    : cfg_(cfg), filter_(cfg.nav, cfg.period_s) {}

void SensorFrontEnd::reset() {
  const FrontEndConfig cfg = cfg_;
  const std::array<SensorCounters, kSensorCount> counters = counters_;
  const SensorCounters motion = motion_counters_;
  const NavCounters nav = filter_.counters();
  *this = SensorFrontEnd(cfg);
  counters_ = counters;  // running totals of the whole run, across time bases
  motion_counters_ = motion;
  filter_.carry_counters(nav);
}

bool SensorFrontEnd::confirm_candidate(SensorId id, TimeNs t_ns, const Values& values) {
  // Untrusted (start-up or stale): confirm_samples mutually consistent samples in a row.
  const std::size_t i = idx(id);
  if (candidate_count_[i] > 0 && consistent(id, candidate_[i], candidate_ns_[i], values, t_ns)) {
    ++candidate_count_[i];
  } else {
    if (candidate_count_[i] > 0) {
      ++counters_[i].unconfirmed;
    }
    candidate_count_[i] = 1;
  }
  candidate_[i] = values;
  candidate_ns_[i] = t_ns;
  have_seen_[i] = true;
  last_seen_ns_[i] = t_ns;
  return candidate_count_[i] >= cfg_.plausibility.confirm_samples;
}

bool SensorFrontEnd::admit(SensorId id, TimeNs t_ns, bool finite, bool flag_valid, bool in_envelope,
                           const Values& values) {
  const std::size_t i = idx(id);
  SensorCounters& c = counters_[i];
  if (!finite) {
    ++c.rejected_non_finite;
    return false;
  }
  const TimeNs timeout_ns = static_cast<TimeNs>(cfg_.timeout_ms[i] * 1e6);
  if (clock_set_ && t_ns > now_ns_) {
    ++c.rejected_future;
    return false;
  }
  if (clock_set_ && t_ns < now_ns_ - timeout_ns) {
    ++c.rejected_too_old;
    return false;
  }
  if (have_seen_[i] && t_ns < last_seen_ns_[i]) {
    ++c.rejected_out_of_order;
    return false;
  }
  // Refused so far without a trace; from here on the call may change the sensor's state, so the
  // previous call's undo (withdraw_last) gives way to this one's.
  save_undo(id, t_ns);
  // A refused or invalid-flagged sample moves neither the ordering nor the health on its own: a
  // random frame that only passed the CRC must cost a counted rejection, not the genuine stream.
  // The sensor is degraded after confirm_samples such samples in a row (a sensor that lost its
  // lock or sends nonsense sends them every sample).
  const auto refuse_bad = [&]() {
    bad_run_[i] =
        bad_run_[i] < 0xFFFFU ? static_cast<std::uint16_t>(bad_run_[i] + 1U) : bad_run_[i];
    if (bad_run_[i] >= cfg_.plausibility.confirm_samples) {
      latest_invalid_[i] = true;
    }
    return false;
  };
  if (!flag_valid) {
    ++c.invalid;
    return refuse_bad();
  }
  if (!in_envelope) {
    ++c.rejected_implausible;
    return refuse_bad();
  }
  const bool trusted = have_valid_[i] && t_ns - last_valid_ns_[i] <= timeout_ns;
  if (trusted) {
    if (!consistent(id, valid_values_[i], last_valid_ns_[i], values, t_ns)) {
      ++c.rejected_implausible;
      return refuse_bad();
    }
  } else if (!confirm_candidate(id, t_ns, values)) {
    return false;
  }
  candidate_count_[i] = 0;
  have_seen_[i] = true;
  last_seen_ns_[i] = t_ns;
  latest_invalid_[i] = false;
  bad_run_[i] = 0;
  valid_values_[i] = values;
  mark_valid(id, t_ns);
  return true;
}

bool SensorFrontEnd::refused_by_time_rules(SensorId id, bool motion, TimeNs t_ns,
                                           TimeNs earliest_now_ns, bool check_order) const {
  const std::size_t i = idx(id);
  const TimeNs timeout_ns = static_cast<TimeNs>(cfg_.timeout_ms[i] * 1e6);
  if (t_ns < earliest_now_ns - timeout_ns) {
    return true;  // too old at the earliest step, and older at every later one
  }
  if (!check_order) {
    return false;
  }
  if (motion) {
    return have_motion_ && t_ns <= last_motion_ns_;
  }
  return have_seen_[i] && t_ns < last_seen_ns_[i];
}

bool SensorFrontEnd::consistent(SensorId id, const Values& a, TimeNs a_ns, const Values& b,
                                TimeNs b_ns) const {
  const PlausibilityConfig& p = cfg_.plausibility;
  const double dt_s = ns_to_s(std::max<TimeNs>(b_ns - a_ns, 0));
  double limit = 0.0;
  switch (id) {
    case SensorId::kDvl:
      limit = p.accel_max_m_s2 * dt_s + p.velocity_margin_m_s;
      break;
    case SensorId::kPosition:
      limit = p.speed_max_m_s * dt_s + p.position_margin_m;
      break;
    case SensorId::kDepth:
      limit = p.depth_rate_max_m_s * dt_s + p.depth_margin_m;
      break;
    case SensorId::kAhrs:
      // The heading wraps: compare the shortest way round. v[1] is the yaw rate.
      return std::abs(std::remainder(b.v[0] - a.v[0], 2.0 * std::numbers::pi)) <=
                 p.yaw_rate_max_rad_s * dt_s + p.heading_margin_rad &&
             std::abs(b.v[1] - a.v[1]) <= p.yaw_accel_max_rad_s2 * dt_s + p.yaw_rate_margin_rad_s;
  }
  for (std::size_t k = 0; k < a.n; ++k) {
    if (!(std::abs(b.v[k] - a.v[k]) <= limit)) {
      return false;
    }
  }
  return true;
}

void SensorFrontEnd::mark_valid(SensorId id, TimeNs t_ns) {
  ++counters_[idx(id)].accepted;
  have_valid_[idx(id)] = true;
  last_valid_ns_[idx(id)] = t_ns;
}

void SensorFrontEnd::save_undo(SensorId id, TimeNs t_ns) {
  const std::size_t i = idx(id);
  undo_[i] = Undo{true,
                  false,
                  t_ns,
                  last_valid_ns_[i],
                  last_seen_ns_[i],
                  have_valid_[i],
                  have_seen_[i],
                  latest_invalid_[i],
                  bad_run_[i],
                  valid_values_[i],
                  candidate_[i],
                  candidate_ns_[i],
                  candidate_count_[i],
                  dvl_,
                  depth_,
                  depth_rate_m_s_,
                  x_m_,
                  y_m_,
                  dr_time_ns_,
                  dr_started_};
}

bool SensorFrontEnd::withdraw_last(SensorId id, TimeNs t_ns) {
  if (id == SensorId::kAhrs) {
    return false;
  }
  const std::size_t i = idx(id);
  Undo& u = undo_[i];
  if (!u.armed || u.t_ns != t_ns) {
    return false;
  }
  last_valid_ns_[i] = u.last_valid_ns;
  last_seen_ns_[i] = u.last_seen_ns;
  have_valid_[i] = u.have_valid;
  have_seen_[i] = u.have_seen;
  latest_invalid_[i] = u.latest_invalid;
  bad_run_[i] = u.bad_run;
  valid_values_[i] = u.valid_values;
  candidate_[i] = u.candidate;
  candidate_ns_[i] = u.candidate_ns;
  candidate_count_[i] = u.candidate_count;
  // The sensor's own output state only: another sensor's samples since then stay.
  if (id == SensorId::kDvl) {
    dvl_ = u.dvl;
  } else if (id == SensorId::kPosition) {
    x_m_ = u.x_m;
    y_m_ = u.y_m;
    dr_time_ns_ = u.dr_time_ns;
    dr_started_ = u.dr_started;
  } else {
    depth_ = u.depth;
    depth_rate_m_s_ = u.depth_rate_m_s;
  }
  if (u.in_filter) {
    static constexpr std::array<NavAid, 3> kAid{NavAid::kDvl, NavAid::kPosition, NavAid::kDepth};
    (void)filter_.withdraw(kAid[i], u.t_ns);
  }
  u.armed = false;
  ++counters_[i].withdrawn;
  return true;
}

void SensorFrontEnd::contest_last(SensorId id, TimeNs t_ns) {
  if (id != SensorId::kAhrs) {
    contest_[idx(id)] = Contest{true, t_ns};
  }
}

SensorFrontEnd::Values SensorFrontEnd::contest_reference(SensorId id, const Values& before) const {
  const bool usable = nav_.health == NavHealth::kOk || nav_.health == NavHealth::kDegraded ||
                      nav_.health == NavHealth::kDeadReckoning;
  if (cfg_.velocity_policy != VelocityPolicy::kFilter || !usable) {
    return before;
  }
  const control::StateEstimate& e = nav_.estimate;
  switch (id) {
    case SensorId::kDvl:
      return Values{{e.body_vel(0), e.body_vel(1), e.body_vel(2)}, 3};
    case SensorId::kPosition:
      return Values{{e.pose(0), e.pose(1), 0.0}, 2};
    case SensorId::kDepth:
      return Values{{e.pose(2), 0.0, 0.0}, 1};
    case SensorId::kAhrs:
      break;
  }
  return before;
}

bool SensorFrontEnd::resolve_contest(SensorId id, TimeNs t_ns, bool usable, const Values& values) {
  const std::size_t i = idx(id);
  const Contest contest = contest_[i];
  contest_[i] = Contest{};
  const Undo& u = undo_[i];
  // A decision needs the contested sample admitted as the sensor's valid value over a trusted
  // reference, and this one admissible in its place (time, order and rate limit against the
  // state before it); otherwise this sample is judged by the rules alone, as any other.
  if (!contest.pending || !usable || !u.armed || u.t_ns != contest.t_ns || !u.have_valid ||
      !have_valid_[i] || last_valid_ns_[i] != contest.t_ns) {
    return true;
  }
  const TimeNs timeout_ns = static_cast<TimeNs>(cfg_.timeout_ms[i] * 1e6);
  const bool in_time = !clock_set_ || (t_ns <= now_ns_ && t_ns >= now_ns_ - timeout_ns);
  const bool in_order = !u.have_seen || t_ns >= u.last_seen_ns;
  const bool trusted_before = t_ns - u.last_valid_ns <= timeout_ns;
  if (!in_time || !in_order ||
      (trusted_before && !consistent(id, u.valid_values, u.last_valid_ns, values, t_ns))) {
    return true;
  }
  const auto distance = [](const Values& a, const Values& b) {
    double d = 0.0;
    for (std::size_t k = 0; k < a.n; ++k) {
      d = std::max(d, std::abs(a.v[k] - b.v[k]));
    }
    return d;
  };
  const Values reference = contest_reference(id, u.valid_values);
  if (distance(values, reference) < distance(valid_values_[i], reference)) {
    (void)withdraw_last(id, contest.t_ns);
    return true;
  }
  ++counters_[i].contested;
  return false;
}

bool SensorFrontEnd::on_dvl(const DvlSample& s) {
  const PlausibilityConfig& p = cfg_.plausibility;
  const bool finite = std::isfinite(s.u_m_s) && std::isfinite(s.v_m_s) && std::isfinite(s.w_m_s);
  const bool in_envelope = !s.clipped && std::abs(s.u_m_s) <= p.speed_max_m_s &&
                           std::abs(s.v_m_s) <= p.speed_max_m_s &&
                           std::abs(s.w_m_s) <= p.speed_max_m_s;
  const Values values{{s.u_m_s, s.v_m_s, s.w_m_s}, 3};
  if (!resolve_contest(SensorId::kDvl, s.time_ns, finite && s.bottom_lock && in_envelope, values)) {
    return false;
  }
  if (!admit(SensorId::kDvl, s.time_ns, finite, s.bottom_lock, in_envelope, values)) {
    return false;
  }
  // Integrate up to this sample with the old velocity before the new one takes over.
  if (dr_started_ && s.time_ns > dr_time_ns_) {
    advance_dead_reckoning(s.time_ns, predicted_velocity(s.time_ns));
  }
  dvl_ = s;
  if (cfg_.velocity_policy == VelocityPolicy::kFilter) {
    undo_[idx(SensorId::kDvl)].in_filter =
        filter_.on_dvl(s.time_ns, Eigen::Vector3d(s.u_m_s, s.v_m_s, s.w_m_s), now_ns_);
  }
  return true;
}

bool SensorFrontEnd::on_position(const PositionFix& s) {
  const double limit = cfg_.plausibility.position_max_m;
  const bool finite = std::isfinite(s.x_m) && std::isfinite(s.y_m);
  const bool in_envelope = std::abs(s.x_m) <= limit && std::abs(s.y_m) <= limit;
  const Values values{{s.x_m, s.y_m, 0.0}, 2};
  if (!resolve_contest(SensorId::kPosition, s.time_ns, finite && s.valid && in_envelope, values)) {
    return false;
  }
  if (!admit(SensorId::kPosition, s.time_ns, finite, s.valid, in_envelope, values)) {
    return false;
  }
  x_m_ = s.x_m;
  y_m_ = s.y_m;
  dr_time_ns_ = s.time_ns;
  dr_started_ = true;
  if (cfg_.velocity_policy == VelocityPolicy::kFilter) {
    undo_[idx(SensorId::kPosition)].in_filter =
        filter_.on_position(s.time_ns, s.x_m, s.y_m, now_ns_);
  }
  return true;
}

bool SensorFrontEnd::on_depth(const DepthSample& s) {
  const PlausibilityConfig& p = cfg_.plausibility;
  constexpr std::size_t kId = idx(SensorId::kDepth);
  const bool finite = std::isfinite(s.depth_m);
  const bool in_envelope = s.depth_m >= p.depth_min_m && s.depth_m <= p.depth_max_m;
  const Values values{{s.depth_m, 0.0, 0.0}, 1};
  if (!resolve_contest(SensorId::kDepth, s.time_ns, finite && s.valid && in_envelope, values)) {
    return false;
  }
  const bool had_valid = have_valid_[kId];
  const DepthSample previous = depth_;
  if (!admit(SensorId::kDepth, s.time_ns, finite, s.valid, in_envelope, values)) {
    return false;
  }
  if (had_valid && s.time_ns > previous.time_ns) {
    depth_rate_m_s_ = (s.depth_m - previous.depth_m) / ns_to_s(s.time_ns - previous.time_ns);
  }
  depth_ = s;
  if (cfg_.velocity_policy == VelocityPolicy::kFilter) {
    undo_[idx(SensorId::kDepth)].in_filter = filter_.on_depth(s.time_ns, s.depth_m, now_ns_);
  }
  return true;
}

bool SensorFrontEnd::on_ahrs(const AhrsSample& s) {
  const PlausibilityConfig& p = cfg_.plausibility;
  const bool finite = std::isfinite(s.heading_rad) && std::isfinite(s.yaw_rate_rad_s);
  const bool in_envelope = std::abs(s.heading_rad) <= 2.0 * std::numbers::pi &&
                           std::abs(s.yaw_rate_rad_s) <= p.yaw_rate_max_rad_s;
  if (!admit(SensorId::kAhrs, s.time_ns, finite, s.valid, in_envelope,
             Values{{s.heading_rad, s.yaw_rate_rad_s, 0.0}, 2})) {
    return false;
  }
  ahrs_ = s;
  if (cfg_.velocity_policy == VelocityPolicy::kFilter) {
    (void)filter_.on_gyro(s.time_ns, s.yaw_rate_rad_s, now_ns_);
    (void)filter_.on_heading(s.time_ns, s.heading_rad, now_ns_);
  }
  return true;
}

bool SensorFrontEnd::withdraw_last_motion(TimeNs t_ns) {
  MotionUndo& u = motion_undo_;
  if (!u.armed || u.t_ns != t_ns) {
    return false;
  }
  last_motion_ns_ = u.last_motion_ns;
  have_motion_ = u.have_motion;
  motion_valid_ = u.motion_valid;
  have_motion_valid_ = u.have_motion_valid;
  if (u.in_filter) {
    (void)filter_.withdraw_accel(u.t_ns);
  }
  u.armed = false;
  ++motion_counters_.withdrawn;
  return true;
}

bool SensorFrontEnd::motion_consistent(const AhrsMotionSample& ref,
                                       const AhrsMotionSample& s) const {
  const TimeNs timeout_ns = static_cast<TimeNs>(cfg_.timeout_ms[idx(SensorId::kAhrs)] * 1e6);
  if (s.time_ns - ref.time_ns > timeout_ns) {
    return true;  // too long ago to be a reference
  }
  const PlausibilityConfig& p = cfg_.plausibility;
  const double limit = p.jerk_max_m_s3 * ns_to_s(s.time_ns - ref.time_ns) + p.accel_margin_m_s2;
  return std::abs(s.accel_x_m_s2 - ref.accel_x_m_s2) <= limit &&
         std::abs(s.accel_y_m_s2 - ref.accel_y_m_s2) <= limit &&
         std::abs(s.accel_z_m_s2 - ref.accel_z_m_s2) <= limit;
}

void SensorFrontEnd::contest_last_motion(TimeNs t_ns) {
  motion_contest_ = Contest{true, t_ns};
}

bool SensorFrontEnd::resolve_motion_contest(const AhrsMotionSample& s, bool usable) {
  const Contest contest = motion_contest_;
  motion_contest_ = Contest{};
  const MotionUndo& u = motion_undo_;
  if (!contest.pending || !usable || !u.armed || u.t_ns != contest.t_ns || !u.have_motion_valid ||
      !have_motion_valid_ || motion_valid_.time_ns != contest.t_ns) {
    return true;
  }
  const TimeNs timeout_ns = static_cast<TimeNs>(cfg_.timeout_ms[idx(SensorId::kAhrs)] * 1e6);
  const bool in_time = !clock_set_ || (s.time_ns <= now_ns_ && s.time_ns >= now_ns_ - timeout_ns);
  const bool in_order = !u.have_motion || s.time_ns > u.last_motion_ns;
  if (!in_time || !in_order || !motion_consistent(u.motion_valid, s)) {
    return true;
  }
  const auto distance = [&u](const AhrsMotionSample& m) {
    return std::max({std::abs(m.accel_x_m_s2 - u.motion_valid.accel_x_m_s2),
                     std::abs(m.accel_y_m_s2 - u.motion_valid.accel_y_m_s2),
                     std::abs(m.accel_z_m_s2 - u.motion_valid.accel_z_m_s2)});
  };
  if (distance(s) < distance(motion_valid_)) {
    (void)withdraw_last_motion(contest.t_ns);
    return true;
  }
  ++motion_counters_.contested;
  return false;
}

bool SensorFrontEnd::on_ahrs_motion(const AhrsMotionSample& s) {
  if (!resolve_motion_contest(s, s.valid && std::isfinite(s.accel_x_m_s2) &&
                                     std::isfinite(s.accel_y_m_s2) &&
                                     std::isfinite(s.accel_z_m_s2))) {
    return false;
  }
  motion_undo_ = MotionUndo{true,         false,         s.time_ns,         last_motion_ns_,
                            have_motion_, motion_valid_, have_motion_valid_};
  const bool finite = std::isfinite(s.accel_x_m_s2) && std::isfinite(s.accel_y_m_s2) &&
                      std::isfinite(s.accel_z_m_s2);
  if (!finite) {
    ++motion_counters_.rejected_non_finite;
    return false;
  }
  if (clock_set_ && s.time_ns > now_ns_) {
    ++motion_counters_.rejected_future;
    return false;
  }
  if (clock_set_ &&
      s.time_ns < now_ns_ - static_cast<TimeNs>(cfg_.timeout_ms[idx(SensorId::kAhrs)] * 1e6)) {
    ++motion_counters_.rejected_too_old;
    return false;
  }
  if (have_motion_ && s.time_ns <= last_motion_ns_) {
    ++motion_counters_.rejected_out_of_order;
    return false;
  }
  if (s.valid && (std::abs(s.accel_x_m_s2) > cfg_.plausibility.accel_max_m_s2 ||
                  std::abs(s.accel_y_m_s2) > cfg_.plausibility.accel_max_m_s2 ||
                  std::abs(s.accel_z_m_s2) > cfg_.plausibility.accel_max_m_s2)) {
    ++motion_counters_.rejected_implausible;
    return false;
  }
  // The rate limit against the latest admitted sample (a refused one never becomes the
  // reference, so one hostile sample cannot lock the real stream out beyond the timeout).
  if (s.valid && have_motion_valid_ && !motion_consistent(motion_valid_, s)) {
    ++motion_counters_.rejected_implausible;
    return false;
  }
  if (!s.valid) {  // counted; moves no ordering (a stray must not lock the stream out)
    ++motion_counters_.invalid;
    return false;
  }
  have_motion_ = true;
  last_motion_ns_ = s.time_ns;
  motion_valid_ = s;
  have_motion_valid_ = true;
  ++motion_counters_.accepted;
  if (cfg_.velocity_policy == VelocityPolicy::kFilter) {
    motion_undo_.in_filter = filter_.on_accel(
        s.time_ns, Eigen::Vector3d(s.accel_x_m_s2, s.accel_y_m_s2, s.accel_z_m_s2), now_ns_);
  }
  return true;
}

bool SensorFrontEnd::dvl_fresh(TimeNs now_ns) const {
  constexpr std::size_t kDvl = idx(SensorId::kDvl);
  return have_valid_[kDvl] && now_ns >= last_valid_ns_[kDvl] &&
         ns_to_s(now_ns - last_valid_ns_[kDvl]) <= cfg_.timeout_ms[kDvl] * 1e-3;
}

void SensorFrontEnd::record_applied_force(TimeNs t_ns, const control::Vec4& force) {
  if (!force.allFinite()) {
    return;
  }
  force_head_ = force_count_ == 0 ? 0 : (force_head_ + 1) % kForceHistory;
  forces_[force_head_] = AppliedForce{t_ns, force};
  force_count_ = std::min(force_count_ + 1, kForceHistory);
}

control::Vec4 SensorFrontEnd::predicted_velocity(TimeNs now_ns) const {
  control::Vec4 v(dvl_.u_m_s, dvl_.v_m_s, dvl_.w_m_s, ahrs_.yaw_rate_rad_s);
  if (cfg_.velocity_policy != VelocityPolicy::kModel || !have_valid_[idx(SensorId::kDvl)] ||
      now_ns <= dvl_.time_ns) {
    return v;
  }
  // Euler steps of at most kStepNs from the DVL sample time to now; r is held from the AHRS.
  // At most kMaxModelSteps steps (the last 320 ms): an older sample is held until then, so the
  // cost is bounded whatever the sample's age (a bottom lock regained after an hour, a Sync far
  // ahead).
  constexpr TimeNs kStepNs = 5 * kNsPerMs;
  constexpr TimeNs kMaxModelSteps = 64;
  const control::Vec4 m = control::mass_diagonal(cfg_.model);
  TimeNs t = std::max(dvl_.time_ns, now_ns - kMaxModelSteps * kStepNs);
  while (t < now_ns) {
    const TimeNs h = std::min(kStepNs, now_ns - t);
    control::Vec4 f = control::Vec4::Zero();
    for (std::size_t k = 0; k < force_count_; ++k) {
      const AppliedForce& a = forces_[(force_head_ + kForceHistory - k) % kForceHistory];
      if (a.time_ns <= t) {
        f = a.force;
        break;
      }
    }
    const control::Vec4 acc = (control::hydrodynamics_g(cfg_.model, v) + f).cwiseQuotient(m);
    v.head<3>() += acc.head<3>() * ns_to_s(h);
    t += h;
  }
  return v;
}

void SensorFrontEnd::advance_dead_reckoning(TimeNs now_ns, const control::Vec4& body_vel) {
  if (!dr_started_ || now_ns <= dr_time_ns_) {
    return;
  }
  if (dvl_fresh(now_ns)) {
    const double dt_s = ns_to_s(now_ns - dr_time_ns_);
    const double c = std::cos(ahrs_.heading_rad);
    const double s = std::sin(ahrs_.heading_rad);
    x_m_ += (c * body_vel(0) - s * body_vel(1)) * dt_s;
    y_m_ += (s * body_vel(0) + c * body_vel(1)) * dt_s;
  }
  dr_time_ns_ = now_ns;
}

control::StateEstimate SensorFrontEnd::estimate(TimeNs now_ns) {
  if (cfg_.velocity_policy == VelocityPolicy::kFilter) {
    nav_ = filter_.step(now_ns);
    return nav_.estimate;
  }
  control::StateEstimate x;
  x.body_vel = dvl_fresh(now_ns)
                   ? predicted_velocity(now_ns)
                   : control::Vec4(dvl_.u_m_s, dvl_.v_m_s, dvl_.w_m_s, ahrs_.yaw_rate_rad_s);
  advance_dead_reckoning(now_ns, x.body_vel);
  x.pose << x_m_, y_m_, depth_.depth_m, ahrs_.heading_rad;
  return x;
}

Health SensorFrontEnd::health(TimeNs now_ns) const {
  Health h;
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    SensorStatus st = SensorStatus::kMissing;
    h.age_s[i] = std::numeric_limits<double>::infinity();
    if (have_valid_[i]) {
      h.age_s[i] = ns_to_s(now_ns - last_valid_ns_[i]);
      // A sample time after now cannot be fresh (the time rules refuse one; this is the guard
      // should the clock ever run backwards without a reset).
      if (h.age_s[i] < 0.0 || h.age_s[i] > cfg_.timeout_ms[i] * 1e-3) {
        st = SensorStatus::kStale;
      } else if (latest_invalid_[i]) {
        st = SensorStatus::kDegraded;
      } else {
        st = SensorStatus::kOk;
      }
    }
    h.status[i] = st;
    if (cfg_.required[i] && !usable(st)) {
      h.failed_required_mask = static_cast<std::uint8_t>(h.failed_required_mask | (1U << i));
    }
  }
  if (cfg_.velocity_policy == VelocityPolicy::kFilter) {
    h.nav = nav_.health;
    if (!usable(h.nav)) {
      h.failed_required_mask = static_cast<std::uint8_t>(h.failed_required_mask | kNavFailedBit);
    }
  }
  return h;
}

}  // namespace auv::firmware
