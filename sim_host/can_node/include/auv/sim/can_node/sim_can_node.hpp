// The simulator's CAN node: the plant seen through the vehicle's bus. It plays the sensors (DVL,
// position fix, pressure depth, AHRS, each at its own rate, latency and noise), the thruster ESCs
// (first-order lag, saturation, zero output on stale setpoints or when disarmed, telemetry), the
// simulator heartbeat, a scripted topside (arm, start trajectory) and, in lock-step, the Sync
// master. Only frames cross between it and the firmware: the firmware never sees the truth.
//
// Time: sim time t starts at 0; bus time = t + bus_epoch_ns (lock-step: epoch 0, so bus time is
// sim time; real time: the CLOCK_MONOTONIC instant of t = 0, shared with auv-fw on one host).
// Everything advances in ticks of NodeConfig::tick_ms; a lock-step period is a whole number of
// ticks. Sample k of a sensor at rate_hz is taken on the first tick at or after its ideal instant
// round(k * 1e9 / rate_hz) ns, so any rate up to the tick rate is exact on average (3 Hz gives 3
// samples in every simulated second) and runs stay deterministic. Host code; allocation happens
// in the constructor only.
//
// Sample times (docs/firmware.md, "Time base"): lock-step, sample_time is bus time (the node owns
// time; Sync is the reference, TimeSync is ignored). Real time on SocketCAN (NodeClock), the
// node has its own clock, CLOCK_MONOTONIC + a configurable offset, and follows auv-fw's TimeSync
// (proto::TimeSyncFollower): once synchronized it stamps sample_time in firmware time, before that
// in its own time (counted in NodeCounters::unsynchronized_samples). A sensor listed in
// NodeConfig::free_running cannot follow: its sample_time is the node's own clock plus
// free_running_offset_ms, in both modes, and auv-fw has to stamp it on reception.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <random>

#include "auv/control/timestamped_ring.hpp"
#include "auv/hal/can_bus.hpp"
#include "auv/hal/time.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"
#include "auv/protocol/time_sync.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/plant.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/vehicle/allocation.hpp"

namespace auv::sim::can_node {

using hal::TimeNs;

struct NodeCounters {
  std::uint64_t ticks = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t tx_failures = 0;
  std::uint64_t setpoint_frames = 0;
  std::uint64_t rx_rejected = 0;
  std::uint64_t esc_timeouts = 0;     ///< ticks in which the ESCs zeroed stale setpoints
  std::uint64_t delay_overflows = 0;  ///< sensor frames dropped: delay line full
  std::uint64_t unsynchronized_samples =
      0;                                   ///< following, but stamped in own time (not yet synced)
  std::uint64_t free_running_samples = 0;  ///< samples of NodeConfig::free_running sensors
  std::uint64_t arm_confirms_sent = 0;     ///< scripted topside: answers to an arm challenge
  std::uint64_t commands_refused = 0;      ///< CommandReply outcomes other than accepted/challenge
  std::uint64_t commands_resent = 0;       ///< scripted commands sent again for want of a reply
  std::uint64_t challenges_ignored = 0;    ///< arm challenges seen without an own arm request
};

/// How well the node followed auv-fw's time (real time on SocketCAN).
struct TimeSyncReport {
  bool following = false;
  bool synchronized = false;            ///< at the last sample
  std::int64_t offset_ns = 0;           ///< estimate: firmware time = own time + offset
  std::int64_t true_offset_ns = 0;      ///< -own clock offset (both clocks are CLOCK_MONOTONIC)
  std::int64_t max_abs_error_ns = 0;    ///< |estimate - true| at each TimeSync once locked, max
  std::uint64_t locked_time_syncs = 0;  ///< TimeSyncs received while locked
};

/// The node's clock. Lock-step (default): bus time, TimeSync ignored. Real time over SocketCAN
/// (own = true): the node's own clock reads bus_epoch + t + offset_ns (a simulated clock error
/// between the two computers, on one host) and, with NodeConfig::follow_time_sync, follows
/// TimeSync (reception stamps on the own clock: RxFrame::timestamp_ns + offset_ns).
struct NodeClock {
  bool own = false;
  TimeNs offset_ns = 0;
};

class SimCanNode {
 public:
  /// `geometry` is the thruster layout the plant has (normally the firmware config's).
  SimCanNode(const ScenarioConfig& scenario, const NodeConfig& node,
             const vehicle::AllocationConfig& geometry, hal::CanBus& bus, TimeNs bus_epoch_ns,
             const NodeClock& clock = {});

  /// Sends every frame due at or before sim time `t_ns`: released sensor frames, heartbeats,
  /// thruster telemetry, scripted commands; then, when `sync` is set, Sync(step_index, t).
  void emit(TimeNs t_ns, bool sync, std::uint32_t step_index);
  /// One-process lock-step: called with each delayed sensor frame's release time (sim time)
  /// just before emit() sends it, and with emit()'s t_ns after them, so the in-process bus stamps
  /// every frame with the instant it would have reached a real bus. Start-up only.
  void set_release_clock(std::function<void(TimeNs)> clock) { release_clock_ = std::move(clock); }
  /// Reads every waiting frame, stamping setpoints as received at sim time t_ns. Returns true
  /// when a ControllerStatus with `expect_step` (modulo 2^20) was among them.
  bool receive(TimeNs t_ns, std::uint32_t expect_step);
  /// Advances thrusters, plant and sensor sampling by whole ticks up to sim time t_end_ns.
  void advance_to(TimeNs t_end_ns);
  const proto::TimeSyncFollower& time_sync() const { return follower_; }
  TimeSyncReport time_sync_report() const;

  TimeNs time_ns() const { return t_ns_; }
  TimeNs tick_ns() const { return tick_ns_; }
  const PlantState& truth() const { return plant_.state(); }
  const vehicle::ThrustVec& thrust_n() const { return thrust_n_; }
  /// Setpoints as last received (before the ESC timeout), N.
  const std::array<double, vehicle::kMaxThrusters>& setpoints_n() const { return setpoint_n_; }
  const NodeCounters& counters() const { return counters_; }
  /// Last ControllerStatus seen (for logs): wire mode value.
  std::uint8_t firmware_mode() const { return fw_mode_; }

 private:
  struct Pending {
    TimeNs release_ns = 0;
    proto::CanFrame frame{};
  };
  template <typename M>
  void queue_sensor(const M& msg, TimeNs sample_ns, double latency_ms);
  template <typename M>
  void send_now(const M& msg);
  void sample_sensors(TimeNs t_ns);
  // The parts of emit(), in its order: frames whose latency has passed, heartbeats, ESC
  // telemetry, the scripted topside's commands, and on a step the Sync (and its SyncAuth).
  void release_pending(TimeNs t_ns);
  void emit_heartbeats(TimeNs t_ns);
  void emit_telemetry(TimeNs t_ns);
  void script_topside(TimeNs t_ns);
  void emit_sync(TimeNs t_ns, std::uint32_t step_index);
  void record_velocity();
  Eigen::Vector3d free_acceleration() const;
  /// The sampled sensors, the index of their rates and sample counts.
  enum class Sensor : std::size_t { kDvl, kPosition, kDepth, kAhrs, kCount };
  /// True (and counts the sample) when the sensor's next ideal instant is at or before t_ns.
  bool sample_due(Sensor sensor, TimeNs t_ns);
  /// Low 14 bits of the node's idea of bus time at sim time t_ns, ms: firmware time once
  /// synchronized, else the node's own clock.
  std::uint16_t sample_time_ms(TimeNs t_ns) const;
  TimeNs own_clock_ns(TimeNs t_ns) const { return t_ns + bus_epoch_ns_ + own_clock_offset_ns_; }
  bool time_synchronized(TimeNs t_ns) const {
    return following_ && follower_.synchronized(own_clock_ns(t_ns));
  }
  void on_time_sync(const proto::TimeSync& m, TimeNs rx_ns);
  /// A received setpoint frame: its group's thrusts, arming and reception time (a group
  /// outside the vehicle's is ignored).
  void on_setpoints(const proto::ThrusterSetpoints& sp, TimeNs t_ns);
  /// A CommandReply to the scripted topside: ends the command in flight, retries a refused arm,
  /// confirms a challenge to this node's own arm request (others counted, never confirmed).
  void on_command_reply(const proto::CommandReply& cr, TimeNs t_ns);
  /// The scripted topside's Command: MAC and freshness in authenticated mode, a confirm's nonce.
  void send_command(TimeNs t_ns, proto::CommandCode code, std::uint32_t nonce = 0);
  /// Firmware time in ms at sim time t_ns, as the node knows it (authenticated freshness).
  std::uint32_t firmware_time_ms(TimeNs t_ns) const;
  void send_frame(const proto::CanFrame& f);

  ScenarioConfig scenario_;
  NodeConfig cfg_;
  vehicle::ThrustAllocator geometry_;
  hal::CanBus& bus_;
  TimeNs bus_epoch_ns_;
  TimeNs tick_ns_;
  Plant plant_;
  proto::LinkReceiver receiver_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};

  TimeNs t_ns_ = 0;
  control::Vec4 last_force_ = control::Vec4::Zero();  ///< generalized force of the latest tick
  Eigen::Vector3d accel_bias_m_s2_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_sum_ = Eigen::Vector3d::Zero();  ///< tick means since the last AHRS sample
  std::size_t accel_ticks_ = 0;
  double yaw_rate_bias_rad_s_ = 0.0;
  /// Body velocity at the end of each of the latest 64 ticks, stamped with the tick's sim time
  /// (DVL ping averaging).
  control::TimestampedRing<Eigen::Vector3d, 64> vel_history_;
  static constexpr auto kSensorCount = static_cast<std::size_t>(Sensor::kCount);
  std::array<std::uint64_t, kSensorCount> sample_index_{};  ///< next sample k, by Sensor
  std::array<double, kSensorCount> rate_hz_{};              ///< by Sensor
  std::array<Pending, 128> pending_{};
  std::size_t pending_count_ = 0;
  proto::TxCounters tx_;  ///< rolling counter per ID, advanced only by frames that came out

  std::array<double, vehicle::kMaxThrusters> setpoint_n_{};
  std::array<bool, vehicle::kSetpointFrames> group_armed_{};
  std::array<TimeNs, vehicle::kSetpointFrames> group_rx_ns_{};
  std::array<bool, vehicle::kSetpointFrames> group_seen_{};
  vehicle::ThrustVec thrust_n_;  ///< each thruster at the end of the last tick
  vehicle::ThrustVec
      mean_thrust_n_;  ///< each thruster's mean over the last tick (drives the plant)

  TimeNs next_heartbeat_ns_ = 0;
  TimeNs next_telemetry_ns_ = 0;
  bool armed_sent_ = false;
  bool start_sent_ = false;
  bool confirm_due_ = false;  ///< an arm challenge arrived: confirm it at the next emit()
  /// This topside sent an arm request that no CommandReply answered yet: only then is a
  /// challenge confirmed (never one it did not request).
  bool arm_requested_ = false;
  /// The scripted topside's command awaiting its CommandReply: resent every kCommandRetryNs up
  /// to kCommandSends times (a frame lost on the way, e.g. a real-time firmware's full queue).
  struct InFlight {
    bool active = false;
    proto::CommandCode code = proto::CommandCode::kHold;
    std::uint32_t nonce = 0;
    TimeNs sent_ns = 0;
    int sends = 0;
  };
  InFlight in_flight_{};
  int arm_refusals_ = 0;
  std::uint32_t challenge_nonce_ = 0;
  bool freshness_used_ = false;
  std::uint32_t last_freshness_ms_ = 0;
  std::uint8_t fw_mode_ = 0;
  bool esc_timed_out_ = false;
  TimeNs own_clock_offset_ns_ = 0;
  bool following_ = false;
  proto::TimeSyncFollower follower_{};
  std::function<void(TimeNs)> release_clock_;
  std::int64_t max_abs_sync_error_ns_ = 0;
  std::uint64_t locked_time_syncs_ = 0;
  NodeCounters counters_{};
};

}  // namespace auv::sim::can_node
