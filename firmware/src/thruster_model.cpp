#include "auv/firmware/thruster_model.hpp"

#include <algorithm>
#include <cmath>

namespace auv::firmware {

ThrusterModel::ThrusterModel(const ThrusterModelConfig& cfg, const ThrustAllocator& allocator,
                             double period_s)
    : cfg_(cfg), allocator_(allocator), period_s_(period_s) {
  reset();
}

void ThrusterModel::reset() {
  const auto n = static_cast<Eigen::Index>(allocator_.count());
  thrust_n_.setZero(n);
  last_cmd_n_.setZero(n);
  telemetry_new_.fill(false);
  applied_ = false;
}

void ThrusterModel::on_telemetry(std::size_t thruster, double thrust_n, bool armed, TimeNs rx_ns) {
  if (thruster >= allocator_.count() || !std::isfinite(thrust_n) ||
      (applied_ && rx_ns > last_apply_ns_ + static_cast<TimeNs>(period_s_ * 2e9))) {
    ++counters_.telemetry_rejected;
    return;
  }
  telemetry_n_[thruster] = armed ? thrust_n : 0.0;
  telemetry_rx_ns_[thruster] = rx_ns;
  telemetry_new_[thruster] = true;
}

void ThrusterModel::absorb_telemetry(TimeNs now_ns) {
  const double tau = cfg_.time_constant_s;
  const auto timeout_ns = static_cast<TimeNs>(std::llround(cfg_.telemetry_timeout_ms * 1e6));
  for (Eigen::Index i = 0; i < thrust_n_.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!cfg_.use_telemetry || !telemetry_new_[k]) {
      continue;
    }
    telemetry_new_[k] = false;
    const TimeNs age_ns = now_ns - telemetry_rx_ns_[k];
    if (age_ns >= 0 && age_ns <= timeout_ns) {
      // Carry the ESC's value from its reception to now under the setpoint held meanwhile.
      const double carry = tau > 0.0 ? std::exp(-static_cast<double>(age_ns) * 1e-9 / tau) : 0.0;
      thrust_n_(i) = last_cmd_n_(i) + (telemetry_n_[k] - last_cmd_n_(i)) * carry;
      ++counters_.telemetry_used;
    }
  }
}

ThrustVec ThrusterModel::compensate(const ThrustVec& allocated_n, TimeNs now_ns) {
  absorb_telemetry(now_ns);
  const double tau = cfg_.time_constant_s;
  if (!cfg_.lag_compensation || !(tau > 0.0)) {
    return allocated_n;
  }
  const double w = tau / period_s_ * (1.0 - std::exp(-period_s_ / tau));
  ThrustVec cmd = allocated_n;
  for (Eigen::Index i = 0; i < cmd.size() && i < thrust_n_.size(); ++i) {
    const double max_n = allocator_.config().thrusters[static_cast<std::size_t>(i)].max_thrust_n;
    cmd(i) = std::clamp((allocated_n(i) - w * thrust_n_(i)) / (1.0 - w), -max_n, max_n);
  }
  return cmd;
}

control::Vec4 ThrusterModel::apply(const ThrustVec& setpoint_n, TimeNs now_ns) {
  absorb_telemetry(now_ns);
  const double tau = cfg_.time_constant_s;
  const double decay = tau > 0.0 ? std::exp(-period_s_ / tau) : 0.0;
  const double mean_weight = tau > 0.0 ? tau / period_s_ * (1.0 - decay) : 0.0;
  ThrustVec mean_n = setpoint_n;
  for (Eigen::Index i = 0; i < setpoint_n.size() && i < thrust_n_.size(); ++i) {
    const double t0 = thrust_n_(i);
    const double cmd = setpoint_n(i);
    mean_n(i) = cmd + (t0 - cmd) * mean_weight;
    thrust_n_(i) = cmd + (t0 - cmd) * decay;
  }
  last_cmd_n_ = setpoint_n;
  last_apply_ns_ = now_ns;
  applied_ = true;
  return allocator_.matrix() * mean_n;
}

}  // namespace auv::firmware
