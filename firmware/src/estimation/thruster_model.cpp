#include "auv/firmware/estimation/thruster_model.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "auv/hal/time.hpp"

namespace auv::firmware {

namespace {

using hal::ns_to_s;

/// w = (tau / Ts)(1 - e^{-Ts/tau}): the weight of the starting thrust in the period's mean.
double mean_weight(double tau_s, double period_s) {
  return tau_s > 0.0 ? tau_s / period_s * (1.0 - std::exp(-period_s / tau_s)) : 0.0;
}

/// The full lead's gain c = w / (1 - w) (mean thrust over the period = the allocated thrust).
double full_lead_gain(double tau_s, double period_s) {
  const double w = mean_weight(tau_s, period_s);
  return w / (1.0 - w);
}

/// The largest lead gain whose telemetry loop pole d - (1 - d) c stays within -rho for every
/// thruster at least as slow as safe_s.
double capped_lead_gain(double safe_s, double rho, double period_s) {
  const double d = safe_s > 0.0 ? std::exp(-period_s / safe_s) : 0.0;
  return (rho + d) / (1.0 - d);
}

}  // namespace

std::string_view to_string(LagGroup g) {
  return g == LagGroup::kHeave ? "heave" : "horizontal";
}

ThrusterModel::ThrusterModel(const ThrusterModelConfig& cfg, const ThrustAllocator& allocator,
                             double period_s)
    : cfg_(cfg),
      allocator_(allocator),
      period_s_(period_s),
      period_ns_(static_cast<TimeNs>(std::llround(period_s * 1e9))) {
  // The grid: log-spaced over [min / 2, 2 max] of the uncertainty range.
  const double lo = std::max(1e-3, 0.5 * cfg_.time_constant_min_s);
  const double hi = std::max(lo * 1.01, 2.0 * cfg_.time_constant_max_s);
  for (std::size_t i = 0; i < kLagGridSize; ++i) {
    const double f = static_cast<double>(i) / static_cast<double>(kLagGridSize - 1);
    grid_s_[i] = lo * std::pow(hi / lo, f);
    grid_decay_[i] = std::exp(-period_s_ / grid_s_[i]);
  }
  for (std::size_t k = 0; k < allocator_.count(); ++k) {
    const auto& d = allocator_.config().thrusters[k].direction;
    group_[k] = std::abs(d[2]) >= 0.5 ? LagGroup::kHeave : LagGroup::kHorizontal;
  }
  reset();
}

void ThrusterModel::reset() {
  const auto n = static_cast<Eigen::Index>(allocator_.count());
  thrust_end_n_.setZero(n);
  for (auto& b : bank_n_)
    b.fill(0.0);
  model_n_.fill(0.0);
  held_n_.fill(0.0);
  state_ns_.fill(0);
  refused_in_row_.fill(0);
  for (auto& s : score_)
    s.fill(0.0);
  weight_.fill(0.0);
  telemetry_new_.fill(false);
  telemetry_armed_.fill(false);
  applied_ = false;
  pending_valid_ = false;
  settled_valid_ = false;
  prev_valid_ = false;
  vel_steps_ = 0;
  acc_saa_.fill(0.0);
  for (std::size_t a = 0; a < 4; ++a) {
    prev_other_[a].setZero();
    acc_saz_[a].setZero();
    acc_szz_[a].setZero();
    for (auto& z : acc_sfz_[a])
      z.setZero();
  }
  for (auto& b : acc_saf_)
    b.fill(0.0);
  for (auto& b : acc_sff_)
    b.fill(0.0);
  acc_weight_ = 0.0;
  acc_resid_ok_.fill(false);
  for (std::size_t g = 0; g < kLagGroupCount; ++g) {
    est_[g] = LagEstimate{};
    for (std::size_t k = 0; k < allocator_.count(); ++k)
      est_[g].has_thrusters = est_[g].has_thrusters || static_cast<std::size_t>(group_[k]) == g;
    update_estimate(g);
  }
}

void ThrusterModel::on_telemetry(std::size_t thruster, double thrust_n, bool armed, TimeNs rx_ns) {
  if (thruster >= allocator_.count() || !std::isfinite(thrust_n) ||
      (applied_ && rx_ns > last_apply_ns_ + 2 * period_ns_)) {
    ++counters_.telemetry_rejected;
    return;
  }
  const double z = armed ? thrust_n : 0.0;
  if (telemetry_new_[thruster]) {
    // A second value for this thruster in one step: an ESC sends one a cycle, so one of them is
    // not its report. Keep the one the model predicts better (a stray that is closer moves the
    // model less than the genuine value would have).
    ++counters_.telemetry_duplicates;
    Bank pred{};
    const double old_excess =
        excess_n(thruster, telemetry_n_[thruster], telemetry_rx_ns_[thruster], pred);
    const double new_excess = excess_n(thruster, z, rx_ns, pred);
    const double old_error =
        std::abs(telemetry_n_[thruster] - model_at(thruster, telemetry_rx_ns_[thruster]));
    const bool better =
        new_excess < old_excess ||
        (new_excess == old_excess && std::abs(z - model_at(thruster, rx_ns)) < old_error);
    if (!better) {
      return;
    }
  }
  telemetry_n_[thruster] = z;
  telemetry_armed_[thruster] = armed;
  telemetry_rx_ns_[thruster] = rx_ns;
  telemetry_new_[thruster] = true;
}

double ThrusterModel::bank_decay(std::size_t i, TimeNs dt_ns) const {
  if (dt_ns <= 0)
    return 1.0;
  if (dt_ns == period_ns_)
    return grid_decay_[i];
  return std::exp(-ns_to_s(dt_ns) / grid_s_[i]);
}

double ThrusterModel::model_at(std::size_t k, TimeNs t_ns) const {
  const TimeNs dt_ns = t_ns - state_ns_[k];
  if (dt_ns <= 0)
    return model_n_[k];
  const double tau = est_[static_cast<std::size_t>(group_[k])].tau_s;
  const double carry = tau > 0.0 ? std::exp(-ns_to_s(dt_ns) / tau) : 0.0;
  return held_n_[k] + (model_n_[k] - held_n_[k]) * carry;
}

double ThrusterModel::excess_n(std::size_t k, double z, TimeNs rx_ns, Bank& pred) const {
  const double max_n = allocator_.config().thrusters[k].max_thrust_n;
  const auto g = static_cast<std::size_t>(group_[k]);
  // Every model's prediction of this sample from the last correction, under the held setpoint.
  const TimeNs dt_ns = rx_ns - state_ns_[k];
  const double u = held_n_[k];
  for (std::size_t i = 0; i < kLagGridSize; ++i) {
    pred[i] = u + (bank_n_[k][i] - u) * bank_decay(i, dt_ns);
  }
  if (!std::isfinite(z) || std::abs(z) > (1.0 + cfg_.telemetry_gate_fraction) * max_n) {
    return std::numeric_limits<double>::infinity();
  }
  // Before the lag is identified from telemetry, any model of the grid (and the setpoint) may
  // explain the value, within telemetry_gate_fraction of the limit; once it is, only the
  // plausible models (one grid step wider) and the one in use, within kLagTelemetryGateSigmas
  // of the noise floor: a value the identified lag cannot produce is not this thruster's thrust.
  const bool tight = telemetry_identified_[g];
  const double gate_n =
      tight ? kLagTelemetryGateSigmas * cfg_.id_noise_n : cfg_.telemetry_gate_fraction * max_n;
  double lo = model_at(k, rx_ns);
  double hi = lo;
  if (!tight) {
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  const std::size_t first = tight ? plausible_lo_[g] : 0;
  const std::size_t last = tight ? plausible_hi_[g] : kLagGridSize - 1;
  for (std::size_t i = first; i <= last; ++i) {
    lo = std::min(lo, pred[i]);
    hi = std::max(hi, pred[i]);
  }
  return std::max({lo - gate_n - z, z - hi - gate_n, 0.0});
}

void ThrusterModel::absorb_one(std::size_t k, TimeNs now_ns, TimeNs timeout_ns) {
  const double z = telemetry_n_[k];
  const TimeNs rx_ns = telemetry_rx_ns_[k];
  const TimeNs age_ns = now_ns - rx_ns;
  if (age_ns < 0 || age_ns > timeout_ns || rx_ns < state_ns_[k]) {
    ++counters_.telemetry_late;
    return;
  }
  Bank pred{};
  const double excess = excess_n(k, z, rx_ns, pred);
  const bool consistent = !(excess > 0.0);
  const bool beyond_limit = std::isinf(excess);
  if (failed_[k]) {
    // Failed: never used; consistent values in a row with the open-loop model trust it again.
    ++counters_.telemetry_ignored;
    consistent_in_row_[k] = consistent ? consistent_in_row_[k] + 1 : 0;
    if (consistent_in_row_[k] < kLagTelemetryRecoverCount) {
      return;
    }
    failed_[k] = false;
    consistent_in_row_[k] = 0;
    refused_in_row_[k] = 0;
    ++counters_.telemetry_recovered;
    return;  // the next consistent value corrects the model
  }
  if (!consistent) {
    if (beyond_limit) {
      ++counters_.telemetry_implausible;
    } else {
      ++counters_.telemetry_inconsistent;
    }
    if (++refused_in_row_[k] >= kLagTelemetryFailCount) {
      failed_[k] = true;
      consistent_in_row_[k] = 0;
      ++counters_.telemetry_failed;
    }
    return;
  }
  const auto g = static_cast<std::size_t>(group_[k]);
  if (cfg_.identify && applied_ && telemetry_armed_[k]) {
    for (std::size_t i = 0; i < kLagGridSize; ++i) {
      const double e = z - pred[i];
      score_[g][i] += e * e;
    }
    weight_[g] += 1.0;
    ++counters_.telemetry_scored;
  }
  bank_n_[k].fill(z);
  model_n_[k] = z;
  state_ns_[k] = rx_ns;
  refused_in_row_[k] = 0;
  ++counters_.telemetry_used;
}

void ThrusterModel::absorb_telemetry(TimeNs now_ns) {
  const auto timeout_ns = static_cast<TimeNs>(std::llround(cfg_.telemetry_timeout_ms * 1e6));
  for (std::size_t k = 0; k < allocator_.count(); ++k) {
    if (!cfg_.use_telemetry || !telemetry_new_[k]) {
      continue;
    }
    telemetry_new_[k] = false;
    absorb_one(k, now_ns, timeout_ns);
  }
  for (std::size_t g = 0; g < kLagGroupCount; ++g)
    update_estimate(g);
}

void ThrusterModel::update_estimate(std::size_t g) {
  LagEstimate& e = est_[g];
  const double prior = cfg_.time_constant_s;
  const double n = weight_[g];
  e.samples = n;
  // The best model and the plausible interval (every model when nothing was scored yet).
  const double floor = n * cfg_.id_noise_n * cfg_.id_noise_n;
  Bank resid{};
  for (std::size_t i = 0; i < kLagGridSize; ++i)
    resid[i] = score_[g][i] + floor;
  const GridFit fit = fit_grid(resid, n);
  e.best_s = fit.best_s;
  e.lower_s = grid_s_[fit.lo];
  e.upper_s = grid_s_[fit.hi];
  const double spread = grid_s_[fit.hi] / grid_s_[fit.lo];
  e.confidence = fit_confidence(n, fit.lo, fit.hi);
  e.identified = prior > 0.0 && cfg_.identify && cfg_.use_telemetry && n >= cfg_.id_min_samples &&
                 spread <= cfg_.id_max_spread;
  telemetry_identified_[g] = e.identified;
  // The interval can be overconfident by one grid step (as the lead's safe_s below).
  plausible_lo_[g] = fit.lo > 0 ? fit.lo - 1 : 0;
  plausible_hi_[g] = std::min(fit.hi + 1, kLagGridSize - 1);
  e.from_acceleration = false;
  if (!e.identified && prior > 0.0 && cfg_.identify_from_acceleration &&
      acc_weight_ >= cfg_.id_min_samples) {
    double acc_best_s = prior;
    std::size_t alo = 0;
    std::size_t ahi = kLagGridSize - 1;
    if (acceleration_estimate(g, acc_best_s, alo, ahi) &&
        grid_s_[ahi] / grid_s_[alo] <= cfg_.id_max_spread) {
      e.identified = true;
      e.from_acceleration = true;
      e.best_s = acc_best_s;
      e.lower_s = grid_s_[alo];
      e.upper_s = grid_s_[ahi];
      e.samples = acc_weight_;
      e.confidence = fit_confidence(acc_weight_, alo, ahi);
    }
  }
  if (!(prior > 0.0)) {
    e.tau_s = 0.0;
    e.safe_s = 0.0;
    e.lead_gain = 0.0;
    return;
  }
  e.tau_s = e.identified ? e.best_s : prior;
  // One grid step below the plausible interval (it can be overconfident by one step).
  const double step = std::log(grid_s_[1] / grid_s_[0]);
  e.safe_s = e.identified ? e.lower_s * std::exp(-step) : cfg_.time_constant_min_s;
  e.safe_s = std::min(e.safe_s, e.tau_s);
  e.lead_gain = cfg_.lag_compensation
                    ? std::min(full_lead_gain(e.tau_s, period_s_),
                               capped_lead_gain(e.safe_s, cfg_.lead_pole_bound, period_s_))
                    : 0.0;
}

ThrustVec ThrusterModel::compensate(const ThrustVec& allocated_n, TimeNs now_ns) {
  absorb_telemetry(now_ns);
  if (!cfg_.lag_compensation || !(cfg_.time_constant_s > 0.0)) {
    return allocated_n;
  }
  ThrustVec cmd = allocated_n;
  for (Eigen::Index i = 0; i < cmd.size() && i < thrust_end_n_.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double max_n = allocator_.config().thrusters[k].max_thrust_n;
    const double c = est_[static_cast<std::size_t>(group_[k])].lead_gain;
    const double t0 = model_at(k, now_ns);
    cmd(i) = std::clamp(allocated_n(i) + c * (allocated_n(i) - t0), -max_n, max_n);
  }
  return cmd;
}

void ThrusterModel::forget_until(TimeNs now_ns) {
  if (!applied_ || now_ns <= last_apply_ns_) {
    return;
  }
  const double keep = std::exp(-ns_to_s(now_ns - last_apply_ns_) / cfg_.id_memory_s);
  for (std::size_t g = 0; g < kLagGroupCount; ++g) {
    for (double& s : score_[g])
      s *= keep;
    weight_[g] *= keep;
  }
  for (std::size_t a = 0; a < 4; ++a) {
    acc_saa_[a] *= keep;
    acc_saz_[a] *= keep;
    acc_szz_[a] *= keep;
    for (std::size_t i = 0; i < kLagGridSize; ++i) {
      acc_saf_[a][i] *= keep;
      acc_sff_[a][i] *= keep;
      acc_sfz_[a][i] *= keep;
    }
  }
  acc_weight_ *= keep;
}

void ThrusterModel::pend_bank_forces(const ThrustVec& setpoint_n) {
  for (std::size_t j = 0; j < kLagGridSize; ++j) {
    const double w = mean_weight(grid_s_[j], period_s_);
    control::Vec4 f = control::Vec4::Zero();
    for (Eigen::Index i = 0; i < setpoint_n.size() && i < thrust_end_n_.size(); ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double cmd = setpoint_n(i);
      f += allocator_.matrix().col(i) * (cmd + (bank_n_[k][j] - cmd) * w);
    }
    pending_force_[j] = f;
  }
  pending_valid_ = true;
}

control::Vec4 ThrusterModel::apply(const ThrustVec& setpoint_n, TimeNs now_ns) {
  // Forget in time, then take this step's telemetry.
  forget_until(now_ns);
  absorb_telemetry(now_ns);
  std::array<double, kLagGroupCount> decay{};
  std::array<double, kLagGroupCount> weight{};
  for (std::size_t g = 0; g < kLagGroupCount; ++g) {
    const double tau = est_[g].tau_s;
    decay[g] = tau > 0.0 ? std::exp(-period_s_ / tau) : 0.0;
    weight[g] = mean_weight(tau, period_s_);
  }
  ThrustVec mean_n = setpoint_n;
  for (Eigen::Index i = 0; i < setpoint_n.size() && i < thrust_end_n_.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const auto g = static_cast<std::size_t>(group_[k]);
    // Advance every model to now under the setpoint held so far, then hold the new one.
    const TimeNs dt_ns = now_ns - state_ns_[k];
    const double u = held_n_[k];
    for (std::size_t j = 0; j < kLagGridSize; ++j)
      bank_n_[k][j] = u + (bank_n_[k][j] - u) * bank_decay(j, dt_ns);
    const double t0 = model_at(k, now_ns);
    model_n_[k] = t0;
    state_ns_[k] = now_ns;
    const double cmd = setpoint_n(i);
    held_n_[k] = cmd;
    mean_n(i) = cmd + (t0 - cmd) * weight[g];
    thrust_end_n_(i) = cmd + (t0 - cmd) * decay[g];
  }
  // Every model's mean generalized force over the coming period (the acceleration bank); the
  // period that ends now becomes the one observe_acceleration() waits for (if it was a period).
  const TimeNs since_ns = now_ns - last_apply_ns_;
  settled_valid_ =
      pending_valid_ && applied_ && 2 * since_ns > period_ns_ && since_ns < 2 * period_ns_;
  settled_force_ = pending_force_;
  pending_valid_ = false;
  if (cfg_.identify_from_acceleration) {
    pend_bank_forces(setpoint_n);
  }
  last_apply_ns_ = now_ns;
  applied_ = true;
  return allocator_.matrix() * mean_n;
}

void ThrusterModel::observe_acceleration(const control::Vec4& body_acc,
                                         const control::Vec4& body_vel, bool valid, TimeNs now_ns) {
  const TimeNs dt_ns = now_ns - last_apply_ns_;
  const bool ok = cfg_.identify_from_acceleration && valid && body_acc.allFinite() &&
                  body_vel.allFinite() && settled_valid_ && applied_ && 2 * dt_ns > period_ns_ &&
                  dt_ns < 2 * period_ns_;
  settled_valid_ = false;
  if (!ok) {
    prev_valid_ = false;
    vel_steps_ = 0;
    return;
  }
  // The mean velocity over the period that ends now (drag acts on it), and per axis the
  // regressors that are not thrust: linear drag, quadratic drag and the axis coupling of a
  // turning vehicle (surge v r, sway u r, yaw u v; none for heave in this 4-DOF model).
  const control::Vec4 mean_vel =
      vel_steps_ > 0 ? control::Vec4(0.5 * (body_vel + prev_vel_)) : body_vel;
  const double u = mean_vel(0);
  const double v = mean_vel(1);
  const double r = mean_vel(3);
  const std::array<double, 4> coupling{v * r, u * r, 0.0, u * v};
  std::array<OtherVec, 4> other{};
  for (std::size_t a = 0; a < 4; ++a) {
    const double va = mean_vel(static_cast<Eigen::Index>(a));
    other[a] << va, va * std::abs(va), coupling[a];
  }
  if (prev_valid_ && vel_steps_ > 1) {
    const control::Vec4 da = body_acc - prev_acc_;
    for (std::size_t a = 0; a < 4; ++a) {
      const auto ax = static_cast<Eigen::Index>(a);
      const OtherVec dz = other[a] - prev_other_[a];
      acc_saa_[a] += da(ax) * da(ax);
      acc_saz_[a] += da(ax) * dz;
      acc_szz_[a] += dz * dz.transpose();
      for (std::size_t i = 0; i < kLagGridSize; ++i) {
        const double df = settled_force_[i](ax) - prev_force_[i](ax);
        acc_saf_[a][i] += da(ax) * df;
        acc_sff_[a][i] += df * df;
        acc_sfz_[a][i] += df * dz;
      }
    }
    acc_weight_ += 1.0;
    refresh_acceleration_fit();
  }
  prev_other_ = other;
  prev_acc_ = body_acc;
  prev_force_ = settled_force_;
  prev_valid_ = true;
  prev_vel_ = body_vel;
  vel_steps_ = std::min(vel_steps_ + 1, 2);
}

double ThrusterModel::axis_fit_r2(std::size_t a, std::size_t i) const {
  // Regressors: 0 the model's force, 1 linear drag, 2 quadratic drag, 3 the axis coupling.
  const double syy = acc_saa_[a];
  if (!(syy > 0.0) || !(acc_sff_[a][i] > 0.0))
    return -1.0;
  Eigen::Matrix4d s;
  Eigen::Vector4d b;
  s(0, 0) = acc_sff_[a][i];
  s.block<1, 3>(0, 1) = acc_sfz_[a][i].transpose();
  s.block<3, 1>(1, 0) = acc_sfz_[a][i];
  s.block<3, 3>(1, 1) = acc_szz_[a];
  b(0) = acc_saf_[a][i];
  b.tail<3>() = acc_saz_[a];
  // Scaled to a unit diagonal; a regressor that never changed (heave's coupling) drops out.
  Eigen::Vector4d scale = Eigen::Vector4d::Zero();
  for (Eigen::Index j = 0; j < 4; ++j)
    scale(j) = s(j, j) > 1e-12 * s(0, 0) ? 1.0 / std::sqrt(s(j, j)) : 0.0;
  // Drag decelerates: its coefficients must be <= 0, or a drag term of the wrong sign acts like
  // one more lag (the velocity holds the past accelerations) and the fit picks a faster thruster.
  // The least-squares fit with every regressor explains the most; if it breaks a sign, the best
  // of the fits with the offending drag terms left out (an active set over two terms).
  double best = -1.0;
  for (const unsigned drop : {0U, 1U, 2U, 3U}) {
    Eigen::Matrix4d m = scale.asDiagonal() * s * scale.asDiagonal();
    Eigen::Vector4d rhs = scale.cwiseProduct(b);
    for (Eigen::Index j = 1; j < 4; ++j) {
      const bool dropped = (j == 1 && (drop & 1U) != 0) || (j == 2 && (drop & 2U) != 0);
      if (dropped || scale(j) == 0.0) {
        m.row(j).setZero();
        m.col(j).setZero();
        m(j, j) = 1.0;
        rhs(j) = 0.0;
      }
    }
    const Eigen::Vector4d c = m.ldlt().solve(rhs);
    if (!c.allFinite() || !(c(0) > 0.0) || c(1) > 0.0 || c(2) > 0.0)
      continue;
    best = std::max(best, std::max(0.0, c.dot(rhs)) / syy);
    if (drop == 0U)
      break;  // every regressor in, signs physical: no subset explains more
  }
  return best;
}

void ThrusterModel::refresh_acceleration_fit() {
  // The group's axes: heave w; horizontal u, v, r. Only for a group that will use it: enough
  // samples and no estimate from telemetry.
  const std::array<std::size_t, 3> horizontal{0, 1, 3};
  for (std::size_t g = 0; g < kLagGroupCount; ++g) {
    acc_resid_ok_[g] = false;
    const LagEstimate& e = est_[g];
    if (acc_weight_ < cfg_.id_min_samples || (e.identified && !e.from_acceleration))
      continue;
    const std::size_t axes = g == static_cast<std::size_t>(LagGroup::kHeave) ? 1 : 3;
    bool ok = true;
    for (std::size_t i = 0; i < kLagGridSize && ok; ++i) {
      double rho = 0.0;
      std::size_t used = 0;
      for (std::size_t m = 0; m < axes; ++m) {
        const double r2 = axis_fit_r2(axes == 1 ? 2 : horizontal[m], i);
        if (r2 >= 0.0) {
          rho += std::sqrt(std::min(r2, 1.0));
          ++used;
        }
      }
      ok = used > 0;
      rho /= static_cast<double>(std::max<std::size_t>(used, 1));
      acc_resid_[g][i] = std::max(1e-9, 1.0 - rho * rho);
    }
    acc_resid_ok_[g] = ok && *std::min_element(acc_resid_[g].begin(), acc_resid_[g].end()) < 1.0;
  }
}

bool ThrusterModel::acceleration_estimate(std::size_t g, double& best_s, std::size_t& lo,
                                          std::size_t& hi) const {
  if (!acc_resid_ok_[g])
    return false;
  const GridFit fit = fit_grid(acc_resid_[g], acc_weight_);
  lo = fit.lo;
  hi = fit.hi;
  best_s = fit.best_s;
  return true;
}

ThrusterModel::GridFit ThrusterModel::fit_grid(const Bank& resid, double n) const {
  std::size_t best = 0;
  for (std::size_t i = 1; i < kLagGridSize; ++i)
    best = resid[i] < resid[best] ? i : best;
  GridFit f{0, kLagGridSize - 1, grid_s_[best]};
  if (!(resid[best] > 0.0)) {
    return f;
  }
  const auto plausible = [&](std::size_t i) {
    return 0.5 * n * std::log(resid[i] / resid[best]) <= kLagPlausibleLogLik;
  };
  f.lo = best;
  f.hi = best;
  while (f.lo > 0 && plausible(f.lo - 1))
    --f.lo;
  while (f.hi + 1 < kLagGridSize && plausible(f.hi + 1))
    ++f.hi;
  if (best > 0 && best + 1 < kLagGridSize) {
    const double ym = std::log(resid[best - 1]);
    const double y0 = std::log(resid[best]);
    const double yp = std::log(resid[best + 1]);
    const double curv = ym - 2.0 * y0 + yp;
    if (curv > 0.0) {
      const double step = std::log(grid_s_[1] / grid_s_[0]);
      f.best_s =
          std::exp(std::log(grid_s_[best]) + std::clamp(0.5 * (ym - yp) / curv, -0.5, 0.5) * step);
    }
  }
  return f;
}

double ThrusterModel::fit_confidence(double n, std::size_t lo, std::size_t hi) const {
  const double span = std::log(grid_s_[kLagGridSize - 1] / grid_s_[0]);
  return std::min(1.0, n / cfg_.id_min_samples) *
         std::clamp(1.0 - std::log(grid_s_[hi] / grid_s_[lo]) / span, 0.0, 1.0);
}

}  // namespace auv::firmware
