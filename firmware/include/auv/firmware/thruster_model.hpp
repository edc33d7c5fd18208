// ThrusterModel: the firmware's estimate of the thrust the thrusters really deliver, so that the
// TDE learns from the force that acted on the vehicle, not from the setpoint (issue: a 50 ms
// thruster lag made GSTA+TDE worse than Delta = 0).
//
// Each thruster is a first-order lag  tau dT/dt = T_cmd - T  driven by the setpoint held over
// the control period. apply() returns the MEAN generalized force B * T over the period that
// starts now (what the TDE pairs with the mean acceleration over that period, tde.hpp):
//   mean T = T_cmd + (T0 - T_cmd) (tau / Ts) (1 - e^{-Ts/tau}),   T(Ts) = T_cmd + (T0 - T_cmd)
//   e^{-Ts/tau}
// A fresh ThrusterTelemetry value (the ESC's own thrust estimate, at most telemetry_timeout_ms
// old) replaces the model's state for that thruster, carried from its reception time to now with
// the same lag. tau = 0 means no lag (the delivered force is the setpoint's).
//
// Real-time safety: allocation-free, exception-free, O(thrusters).
#pragma once

#include <array>
#include <cstdint>

#include "auv/control/types.hpp"
#include "auv/firmware/allocation.hpp"
#include "auv/hal/time.hpp"

namespace auv::firmware {

using hal::TimeNs;

struct ThrusterModelConfig {
  double time_constant_s = 0.05;        ///< first-order lag; 0 = none
  double telemetry_timeout_ms = 300.0;  ///< older ESC telemetry is ignored
  bool use_telemetry = true;
  /// Lead the setpoints so that the MEAN thrust over the coming period is the allocated one:
  /// setpoint = (T_alloc - w T0) / (1 - w), w = (tau / Ts)(1 - e^{-Ts/tau}), clamped to each
  /// thruster's limit. Off: the setpoint is the allocated thrust and the lag acts on it.
  bool lag_compensation = false;
};

struct ThrusterModelCounters {
  std::uint64_t telemetry_used = 0;      ///< telemetry samples that corrected the model
  std::uint64_t telemetry_rejected = 0;  ///< bad index, non-finite, or from the future
};

class ThrusterModel {
 public:
  ThrusterModel(const ThrusterModelConfig& cfg, const ThrustAllocator& allocator, double period_s);

  /// ESC telemetry for thruster i received at rx_ns (its thrust estimate at that instant).
  void on_telemetry(std::size_t thruster, double thrust_n, bool armed, TimeNs rx_ns);
  /// The setpoints to send for the allocated thrust (lag_compensation), from the model's state
  /// now (call before apply(), with the same now_ns, after this step's on_telemetry()).
  ThrustVec compensate(const ThrustVec& allocated_n, TimeNs now_ns);
  /// Setpoints sent now (zero when not armed); returns the mean generalized force over the
  /// coming period and advances the model to its end.
  control::Vec4 apply(const ThrustVec& setpoint_n, TimeNs now_ns);
  /// The modelled thrust of every thruster now.
  const ThrustVec& thrust_n() const { return thrust_n_; }
  const ThrusterModelCounters& counters() const { return counters_; }
  void reset();

 private:
  ThrusterModelConfig cfg_;
  const ThrustAllocator& allocator_;
  double period_s_;
  ThrustVec thrust_n_;    ///< modelled thrust at the start of the next period
  ThrustVec last_cmd_n_;  ///< the setpoint held since the last apply()
  std::array<double, kMaxThrusters> telemetry_n_{};
  std::array<TimeNs, kMaxThrusters> telemetry_rx_ns_{};
  std::array<bool, kMaxThrusters> telemetry_new_{};
  TimeNs last_apply_ns_ = 0;
  bool applied_ = false;
  ThrusterModelCounters counters_{};

  void absorb_telemetry(TimeNs now_ns);
};

}  // namespace auv::firmware
