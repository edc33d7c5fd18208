// Test bench for CanAdapter: an in-process virtual bus with the loop on one node and a scripted
// "vehicle" on the other, which sends protocol frames exactly as the simulator would.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/firmware/drivers/lockstep.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/authority.hpp"
#include "auv/protocol/codec.hpp"
#include "frame_encoder.hpp"

namespace auv::firmware::test {

namespace proto = auv::proto;

/// The shipped config (navigation filter).
inline FirmwareConfig shipped_config() {
  FirmwareConfig cfg;
  std::string err;
  if (!load_config(AUV_FW_DEFAULT_CONFIG, cfg, err)) {
    std::abort();
  }
  return cfg;
}

/// The shipped config with the earlier estimator (hold the latest samples) and every sensor
/// required: the mode, command and frame-handling tests are about the loop, not the estimator,
/// and use samples that are not a consistent motion. One sample trusts a sensor (the trust rule
/// is tested in sensor_frontend_test.cpp and fault_matrix_test.cpp, with the shipped rule).
inline FirmwareConfig default_config() {
  FirmwareConfig cfg = shipped_config();
  cfg.sensors.velocity_policy = auv::firmware::VelocityPolicy::kHold;
  cfg.sensors.required.fill(true);
  cfg.sensors.plausibility.confirm_samples = 1;
  return cfg;
}

/// The firmware's side of the bus with injectable faults: a full transmit queue (ENOBUFS: sends
/// answer kNoSpace) or a dead interface (bus-off / link down: sends answer kError, nothing is
/// received). Pass-through by default.
class FaultBus final : public hal::CanBus {
 public:
  explicit FaultBus(hal::CanBus& inner) : inner_(inner) {}
  hal::SendResult send(const proto::CanFrame& frame) override {
    if (down) {
      ++refused;
      return hal::SendResult::kError;
    }
    if (no_space) {
      ++refused;
      return hal::SendResult::kNoSpace;
    }
    return inner_.send(frame);
  }
  bool receive(hal::RxFrame& out) override {
    if (down) {
      // Frames sent while the interface is down never reach this node.
      while (inner_.receive(out)) {
      }
      return false;
    }
    return inner_.receive(out);
  }
  hal::BusStats stats() const override { return inner_.stats(); }
  bool no_space = false;
  bool down = false;
  std::uint64_t refused = 0;

 private:
  hal::CanBus& inner_;
};

class LoopBench {
 public:
  explicit LoopBench(const FirmwareConfig& cfg)
      : bus_(make_bus_config()),
        vehicle_(bus_.attach()),
        fw_port_(bus_.attach()),
        fault_bus_(*fw_port_),
        loop_(cfg, fault_bus_),
        period_ns_(static_cast<TimeNs>(cfg.loop.period_ms * 1e6)) {}

  /// Real-time scheduling instead of lock-step: poll everything waiting, step at the bench's
  /// clock, drain, advance one period (no Sync frame).
  void rt_step() {
    realtime_ = true;
    bus_.set_time_ns(now_ns_);
    for (int i = 0; i < 1000 && loop_.poll(false).frames > 0; ++i) {
    }
    loop_.step(now_ns_, index_++);
    drain_vehicle();
    now_ns_ += period_ns_;
  }
  FaultBus& faults() { return fault_bus_; }

  /// Encodes and sends one message from the vehicle side (FrameEncoder: the codec's counters).
  template <typename M>
  void send(const M& msg) {
    (void)encoder_.send(*vehicle_, msg);
  }
  void send_raw(const proto::CanFrame& f) { vehicle_->send(f); }
  /// The rolling counter the bench's next frame on `can_id` will carry.
  std::uint8_t next_counter(std::uint32_t can_id) const { return encoder_.counters().next(can_id); }
  /// Authenticated mode: every Sync the bench sends is followed by its SyncAuth under `key`.
  void set_sync_key(const proto::auth::Key& key) {
    sync_key_ = key;
    sync_keyed_ = true;
  }
  void send_sync(const proto::Sync& s) {
    send(s);
    if (sync_keyed_) {
      const std::uint16_t id = proto::data_id(*proto::find_spec(proto::MessageKind::kSync, 0));
      send(proto::SyncAuth{proto::auth::sync_mac(sync_key_, id, s.step_index, s.sim_time_ms),
                           static_cast<std::uint16_t>(s.sim_time_ms & 0xFFFFU)});
    }
  }

  /// Fresh samples of every sensor at the current time (pose and velocity as given).
  void send_sensors(double depth_m = 1.0, bool dvl_lock = true) {
    const auto st = static_cast<std::uint16_t>((now_ns_ / 1'000'000) % proto::kSampleTimeModulo_ms);
    send(proto::Ahrs{true, st, 0.1, 0.0});
    send(proto::AhrsMotion{true, st, {0.0, 0.0, 0.0}});
    send(proto::PressureDepth{true, st, depth_m});
    send(proto::DvlVelocity{dvl_lock, st, 0.0, 0.0, 0.0});
    send(proto::PositionFix{true, st, 0.0, 0.0});
  }
  void send_heartbeat() {
    proto::Heartbeat hb;
    hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kSimulator);
    hb.state = proto::NodeState::kOperational;
    send(hb);
  }
  void send_command(proto::CommandCode code) { send(proto::Command{code, 0, 0, 0, 0}); }
  /// Arms the vehicle the way the topside does (docs/protocol.md, "Command authority"): the arm
  /// request, one step of the kind last run (lock-step step() or rt_step(), sending nothing else,
  /// so the caller's queued frames go with the request) in which the firmware answers with its
  /// challenge, then the arm confirm with that nonce, which the caller's next step applies.
  /// True when a challenge came (false: the request was refused, nothing is confirmed).
  bool arm() {
    send_command(proto::CommandCode::kArm);
    last_reply_seen_ = false;
    if (realtime_) {
      rt_step();
    } else {
      (void)step();
    }
    if (!last_reply_seen_ || last_reply_.outcome != proto::CommandOutcome::kChallenge) {
      return false;
    }
    send(proto::Command{proto::CommandCode::kArmConfirm, 0, 0, last_reply_.nonce, 0});
    return true;
  }

  /// Sends Sync for the current time, lets the loop poll and step, then advances one period.
  /// Returns false when the loop did not see the Sync.
  bool step() {
    realtime_ = false;
    bus_.set_time_ns(now_ns_);
    send_sync(proto::Sync{index_, static_cast<std::uint32_t>(now_ns_ / 1'000'000)});
    // The firmware's lock-step driver (lockstep.hpp): a flood ahead of the Sync takes several
    // bounded polls, as in auv-fw.
    const bool stepped = driver_.poll_and_step().stepped;
    drain_vehicle();
    ++index_;
    now_ns_ += period_ns_;
    return stepped;
  }
  /// Sync, then only the firmware's poll() + step() (no draining, no time advance beyond the
  /// period): the span the loop benchmark measures. Returns whether the Sync was seen.
  bool step_firmware_only() {
    bus_.set_time_ns(now_ns_);
    send_sync(proto::Sync{index_, static_cast<std::uint32_t>(now_ns_ / 1'000'000)});
    const bool stepped = driver_.poll_and_step().stepped;
    ++index_;
    now_ns_ += period_ns_;
    return stepped;
  }
  /// Reads vehicle-side frames until the first setpoint frame; false if none is waiting.
  bool receive_first_setpoint() {
    hal::RxFrame rx;
    while (vehicle_->receive(rx)) {
      if (rx.frame.id == 0x100U) {
        return true;
      }
    }
    return false;
  }
  /// A healthy period: sensors, heartbeat, step.
  bool healthy_step(double depth_m = 1.0) {
    send_sensors(depth_m);
    send_heartbeat();
    return step();
  }
  /// Frames the firmware sent during the last step (setpoints last seen).
  void drain_vehicle() {
    hal::RxFrame rx;
    while (vehicle_->receive(rx)) {
      const proto::AnyDecoded d = proto::decode_any(rx.frame);
      if (const auto* sp = std::get_if<proto::ThrusterSetpoints>(&d.msg)) {
        setpoints_[sp->group] = *sp;
        ++setpoint_frames_;
      } else if (const auto* lt = std::get_if<proto::LoopTiming>(&d.msg)) {
        loop_timing_ = *lt;
        ++loop_timing_frames_;
      } else if (const auto* tl = std::get_if<proto::ThrusterLag>(&d.msg)) {
        thruster_lag_ = *tl;
        ++thruster_lag_frames_;
      } else if (const auto* fs = std::get_if<proto::FailsafeStatus>(&d.msg)) {
        last_failsafe_status_ = *fs;
        ++failsafe_status_frames_;
        if (record_failsafe_status_) {
          failsafe_status_.push_back(*fs);
        }
      } else if (const auto* hb = std::get_if<proto::Heartbeat>(&d.msg)) {
        if (hb->node_id == static_cast<std::uint8_t>(proto::NodeId::kFirmware)) {
          firmware_heartbeat_ = *hb;
          ++firmware_heartbeats_;
        }
      } else if (const auto* cr = std::get_if<proto::CommandReply>(&d.msg)) {
        last_reply_ = *cr;
        last_reply_seen_ = true;
        ++reply_frames_;
      } else if (const auto* ts = std::get_if<proto::TimeSync>(&d.msg)) {
        time_sync_ = *ts;
        time_sync_step_ = loop_.counters().steps;
        ++time_sync_frames_;
      }
    }
  }

  CanAdapter& loop() { return loop_; }
  const proto::ThrusterSetpoints& setpoints(std::uint8_t group) const { return setpoints_[group]; }
  /// Thrust of thruster i as last received on the wire, N.
  double thrust(std::size_t i) const {
    return setpoints_[i / proto::kThrustersPerSetpointFrame]
        .thrust_n[i % proto::kThrustersPerSetpointFrame];
  }
  bool any_thrust() const {
    for (std::size_t i = 0; i < kMaxThrusters; ++i) {
      if (thrust(i) != 0.0)
        return true;
    }
    return false;
  }
  std::uint64_t setpoint_frames() const { return setpoint_frames_; }
  /// The latest LoopTiming frame received and how many arrived.
  const proto::LoopTiming& loop_timing() const { return loop_timing_; }
  std::uint64_t loop_timing_frames() const { return loop_timing_frames_; }
  /// The latest ThrusterLag frame received and how many arrived.
  const proto::ThrusterLag& thruster_lag() const { return thruster_lag_; }
  /// Keep every FailsafeStatus from now on (a growing vector: off by default, so the allocation
  /// tests count none of it).
  void record_failsafe_status() { record_failsafe_status_ = true; }
  /// Every FailsafeStatus the firmware sent since record_failsafe_status(), in order.
  const std::vector<proto::FailsafeStatus>& failsafe_status() const { return failsafe_status_; }
  const proto::FailsafeStatus& last_failsafe_status() const { return last_failsafe_status_; }
  std::uint64_t failsafe_status_frames() const { return failsafe_status_frames_; }
  std::uint64_t thruster_lag_frames() const { return thruster_lag_frames_; }
  /// The latest TimeSync received, the loop's step count when it was, and how many arrived.
  const proto::TimeSync& time_sync() const { return time_sync_; }
  std::uint64_t time_sync_step() const { return time_sync_step_; }
  std::uint64_t time_sync_frames() const { return time_sync_frames_; }
  TimeNs now_ns() const { return now_ns_; }
  /// Moves the bench's clock (the next Sync or rt_step runs at this time).
  void set_now_ns(TimeNs t_ns) { now_ns_ = t_ns; }
  /// The firmware's latest heartbeat as received, and how many arrived.
  const proto::Heartbeat& firmware_heartbeat() const { return firmware_heartbeat_; }
  std::uint64_t firmware_heartbeats() const { return firmware_heartbeats_; }
  /// The latest CommandReply the firmware sent, whether one came since arm() or
  /// clear_reply(), and how many arrived.
  const proto::CommandReply& last_reply() const { return last_reply_; }
  bool reply_seen() const { return last_reply_seen_; }
  void clear_reply() { last_reply_seen_ = false; }
  std::uint64_t reply_frames() const { return reply_frames_; }

 private:
  static hal::VirtualBusConfig make_bus_config() {
    hal::VirtualBusConfig c;
    c.max_nodes = 2;
    c.rx_queue_capacity = 4096;
    c.tx_queue_capacity = 64;
    return c;
  }
  hal::VirtualBus bus_;
  hal::VirtualBusNode* vehicle_;
  hal::VirtualBusNode* fw_port_;
  FaultBus fault_bus_;
  CanAdapter loop_;
  LockstepDriver driver_{loop_};
  TimeNs period_ns_;
  TimeNs now_ns_ = 0;
  std::uint32_t index_ = 0;
  FrameEncoder encoder_;
  std::array<proto::ThrusterSetpoints, kSetpointFrames> setpoints_{};
  std::uint64_t setpoint_frames_ = 0;
  proto::LoopTiming loop_timing_{};
  std::uint64_t loop_timing_frames_ = 0;
  proto::ThrusterLag thruster_lag_{};
  std::vector<proto::FailsafeStatus> failsafe_status_;
  proto::FailsafeStatus last_failsafe_status_{};
  std::uint64_t failsafe_status_frames_ = 0;
  bool record_failsafe_status_ = false;
  std::uint64_t thruster_lag_frames_ = 0;
  proto::TimeSync time_sync_{};
  proto::Heartbeat firmware_heartbeat_{};
  std::uint64_t firmware_heartbeats_ = 0;
  std::uint64_t time_sync_step_ = 0;
  std::uint64_t time_sync_frames_ = 0;
  proto::auth::Key sync_key_{};
  bool sync_keyed_ = false;
  bool realtime_ = false;  ///< the last step was rt_step() (arm() steps the same way)
  proto::CommandReply last_reply_{};
  bool last_reply_seen_ = false;
  std::uint64_t reply_frames_ = 0;
};

}  // namespace auv::firmware::test
