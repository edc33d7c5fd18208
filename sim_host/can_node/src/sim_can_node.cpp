#include "auv/sim/can_node/sim_can_node.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <type_traits>
#include <variant>

namespace auv::sim::can_node {
namespace {

namespace proto = auv::proto;

using hal::kNsPerMs;
/// Scripted topside: a command without a CommandReply after this long is sent again, at most
/// kCommandSends times in all.
constexpr TimeNs kCommandRetryNs = 300 * kNsPerMs;
constexpr int kCommandSends = 4;
/// Arm requests refused as unhealthy are repeated (each after kCommandRetryNs) up to this many
/// requests in all: 5 s of retries.
constexpr int kArmAttempts = 17;

using hal::ms_to_ns;
using hal::ns_to_s;

/// Ideal instant of sample k of a sensor at rate_hz: round(k * 1e9 / rate_hz) ns. Computed from k,
/// not accumulated, so a period that is not a whole number of ns or ticks never drifts.
TimeNs sample_instant_ns(std::uint64_t k, double rate_hz) {
  return static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / rate_hz));
}

}  // namespace

SimCanNode::SimCanNode(const ScenarioConfig& scenario, const NodeConfig& node,
                       const vehicle::AllocationConfig& geometry, hal::CanBus& bus,
                       TimeNs bus_epoch_ns, const NodeClock& clock)
    : scenario_(scenario),
      cfg_(node),
      geometry_(geometry),
      bus_(bus),
      bus_epoch_ns_(bus_epoch_ns),
      tick_ns_(ms_to_ns(node.tick_ms)),
      plant_(scenario.plant, scenario.disturbance, scenario.sim.inner_step_max_s, scenario.initial,
             scenario.surface),
      receiver_(proto::LinkReceiverConfig{8, true}),
      rng_(node.noise_seed),
      rate_hz_{node.dvl.rate_hz, node.position.rate_hz, node.depth.rate_hz, node.ahrs.rate_hz},
      own_clock_offset_ns_(clock.own ? clock.offset_ns : 0),
      following_(clock.own && node.follow_time_sync) {
  thrust_n_.setZero(static_cast<Eigen::Index>(geometry.count));
  mean_thrust_n_.setZero(static_cast<Eigen::Index>(geometry.count));
  // Turn-on biases: drawn once per run, from the same seeded generator as the noise.
  for (Eigen::Index i = 0; i < 3; ++i) {
    accel_bias_m_s2_(i) = cfg_.accel_bias_m_s2 * gauss_(rng_);
  }
  yaw_rate_bias_rad_s_ = cfg_.yaw_rate_bias_rad_s * gauss_(rng_);
  record_velocity();
  sample_sensors(0);
}

namespace {
/// Low 14 bits of a time in ms (floor, also for negative times).
std::uint16_t low_ms(TimeNs t_ns) {
  TimeNs ms = t_ns / kNsPerMs;
  if (t_ns < 0 && ms * kNsPerMs != t_ns)
    --ms;
  TimeNs low = ms % proto::kSampleTimeModulo_ms;
  if (low < 0)
    low += proto::kSampleTimeModulo_ms;
  return static_cast<std::uint16_t>(low);
}
}  // namespace

std::uint16_t SimCanNode::sample_time_ms(TimeNs t_ns) const {
  const TimeNs own = own_clock_ns(t_ns);
  return low_ms(time_synchronized(t_ns) ? follower_.to_master_ns(own) : own);
}

void SimCanNode::on_time_sync(const proto::TimeSync& m, TimeNs rx_ns) {
  if (!following_)
    return;
  (void)follower_.on_time_sync(m, rx_ns + own_clock_offset_ns_);
  if (follower_.locked()) {
    ++locked_time_syncs_;
    const std::int64_t error = follower_.offset_ns() + own_clock_offset_ns_;
    max_abs_sync_error_ns_ = std::max(max_abs_sync_error_ns_, error < 0 ? -error : error);
  }
}

TimeSyncReport SimCanNode::time_sync_report() const {
  TimeSyncReport r;
  r.following = following_;
  r.synchronized = time_synchronized(t_ns_);
  r.offset_ns = follower_.offset_ns();
  r.true_offset_ns = -own_clock_offset_ns_;
  r.max_abs_error_ns = max_abs_sync_error_ns_;
  r.locked_time_syncs = locked_time_syncs_;
  return r;
}

void SimCanNode::send_frame(const proto::CanFrame& f) {
  if (bus_.send(f) == hal::SendResult::kSent) {
    ++counters_.frames_sent;
  } else {
    ++counters_.tx_failures;
  }
}

template <typename M>
void SimCanNode::send_now(const M& msg) {
  const proto::Encoded e = tx_.encode(msg);
  if (e.frame.len == 0) {
    ++counters_.tx_failures;
    return;
  }
  send_frame(e.frame);
}

namespace {
/// Index of a sensor message's sensor in NodeConfig::free_running (dvl, position, depth, ahrs).
template <typename M>
constexpr std::size_t sensor_index() {
  if constexpr (std::is_same_v<M, proto::DvlVelocity>) {
    return 0;
  } else if constexpr (std::is_same_v<M, proto::PositionFix>) {
    return 1;
  } else if constexpr (std::is_same_v<M, proto::PressureDepth>) {
    return 2;
  } else {
    static_assert(std::is_same_v<M, proto::Ahrs> || std::is_same_v<M, proto::AhrsMotion>,
                  "a sensor message without a NodeConfig::free_running entry");
    return 3;
  }
}
}  // namespace

template <typename M>
void SimCanNode::queue_sensor(const M& sampled, TimeNs sample_ns, double latency_ms) {
  // The sensor's clock: a free-running sensor stamps its own, the others the node's.
  M msg = sampled;
  if (cfg_.free_running[sensor_index<M>()]) {
    msg.sample_time_ms = low_ms(own_clock_ns(sample_ns) + ms_to_ns(cfg_.free_running_offset_ms));
    ++counters_.free_running_samples;
  } else if (following_ && !time_synchronized(sample_ns)) {
    ++counters_.unsynchronized_samples;
  }
  const proto::Encoded e = tx_.encode(msg);
  if (e.frame.len == 0) {
    ++counters_.tx_failures;
    return;
  }
  if (pending_count_ == pending_.size()) {
    ++counters_.delay_overflows;
    return;
  }
  // Keep the delay line sorted by release time, stable for equal times.
  const TimeNs release = sample_ns + ms_to_ns(latency_ms);
  std::size_t pos = pending_count_;
  while (pos > 0 && pending_[pos - 1].release_ns > release) {
    pending_[pos] = pending_[pos - 1];
    --pos;
  }
  pending_[pos] = Pending{release, e.frame};
  ++pending_count_;
}

bool SimCanNode::sample_due(Sensor sensor, TimeNs t_ns) {
  const auto i = static_cast<std::size_t>(sensor);
  if (!(rate_hz_[i] > 0.0)) {
    return false;  // an absent sensor (position.rate_hz = 0)
  }
  if (sample_instant_ns(sample_index_[i], rate_hz_[i]) > t_ns) {
    return false;
  }
  ++sample_index_[i];
  return true;
}

Eigen::Vector3d SimCanNode::free_acceleration() const {
  // R^T d2p/dt2 = (du - r v, dv + r u, dw), from the plant's dynamics at the current state with
  // the force of the latest tick (the free surface's heave force included: the AHRS feels it).
  const PlantState& x = plant_.state();
  const Vec4 rho = disturbance_force(scenario_.disturbance, ns_to_s(t_ns_));
  const PlantDerivative d =
      plant_derivative(scenario_.plant, scenario_.surface, x, last_force_, rho);
  const double r = x.body_vel(3);
  return {d.body_acc(0) - r * x.body_vel(1), d.body_acc(1) + r * x.body_vel(0), d.body_acc(2)};
}

void SimCanNode::record_velocity() {
  vel_history_.push(t_ns_, plant_.state().body_vel.head<3>());
}

void SimCanNode::sample_sensors(TimeNs t_ns) {
  const PlantState& x = plant_.state();
  const double t_s = ns_to_s(t_ns);
  if (sample_due(Sensor::kDvl, t_ns)) {
    // Mean over the ping's ticks (the velocity at the end of each), stamped at its middle.
    const auto ticks = static_cast<std::size_t>(std::llround(cfg_.dvl_ping_ms / cfg_.tick_ms));
    const std::size_t n = std::clamp<std::size_t>(ticks, 1, vel_history_.size());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < n; ++k) {
      mean += vel_history_.from_newest(k).value;
    }
    mean /= static_cast<double>(n);
    const TimeNs valid_ns = t_ns - static_cast<TimeNs>(n - 1) * tick_ns_ / 2;
    proto::DvlVelocity m;
    m.bottom_lock = !(cfg_.dvl_dropout_start_s >= 0.0 && t_s >= cfg_.dvl_dropout_start_s &&
                      t_s < cfg_.dvl_dropout_end_s);
    m.sample_time_ms = sample_time_ms(valid_ns);
    m.u_m_s = mean(0) + cfg_.dvl_noise_m_s * gauss_(rng_);
    m.v_m_s = mean(1) + cfg_.dvl_noise_m_s * gauss_(rng_);
    m.w_m_s = mean(2) + cfg_.dvl_noise_m_s * gauss_(rng_);
    queue_sensor(m, t_ns, cfg_.dvl.latency_ms);
  }
  if (sample_due(Sensor::kPosition, t_ns)) {
    proto::PositionFix m;
    const bool dvl_lost = cfg_.dvl_dropout_start_s >= 0.0 && t_s >= cfg_.dvl_dropout_start_s &&
                          t_s < cfg_.dvl_dropout_end_s;
    m.valid = !(cfg_.position_drops_with_dvl && dvl_lost);
    m.sample_time_ms = sample_time_ms(t_ns);
    m.x_m = x.pose(0) + cfg_.position_noise_m * gauss_(rng_);
    m.y_m = x.pose(1) + cfg_.position_noise_m * gauss_(rng_);
    queue_sensor(m, t_ns, cfg_.position.latency_ms);
  }
  if (sample_due(Sensor::kDepth, t_ns)) {
    proto::PressureDepth m;
    m.valid = true;
    m.sample_time_ms = sample_time_ms(t_ns);
    m.depth_m = x.pose(2) + cfg_.depth_noise_m * gauss_(rng_);
    queue_sensor(m, t_ns, cfg_.depth.latency_ms);
  }
  if (sample_due(Sensor::kAhrs, t_ns)) {
    proto::Ahrs m;
    m.valid = true;
    m.sample_time_ms = sample_time_ms(t_ns);
    m.heading_rad = proto::wrap_0_2pi(x.pose(3) + cfg_.heading_noise_rad * gauss_(rng_));
    m.yaw_rate_rad_s =
        x.body_vel(3) + yaw_rate_bias_rad_s_ + cfg_.yaw_rate_noise_rad_s * gauss_(rng_);
    queue_sensor(m, t_ns, cfg_.ahrs.latency_ms);
    if (cfg_.accel_enabled) {
      // Mean free acceleration since the previous sample (an IMU's delta velocity over its
      // output period), from the per-tick accelerations accumulated in advance_to().
      const Eigen::Vector3d mean =
          accel_ticks_ > 0 ? Eigen::Vector3d(accel_sum_ / static_cast<double>(accel_ticks_))
                           : free_acceleration();
      accel_sum_.setZero();
      accel_ticks_ = 0;
      proto::AhrsMotion a;
      a.valid = true;
      a.sample_time_ms = m.sample_time_ms;
      for (std::size_t i = 0; i < 3; ++i) {
        const auto k = static_cast<Eigen::Index>(i);
        a.accel_m_s2[i] = mean(k) + accel_bias_m_s2_(k) + cfg_.accel_noise_m_s2 * gauss_(rng_);
      }
      queue_sensor(a, t_ns, cfg_.ahrs.latency_ms);
    }
  }
}

void SimCanNode::emit(TimeNs t_ns, bool sync, std::uint32_t step_index) {
  release_pending(t_ns);
  emit_heartbeats(t_ns);
  emit_telemetry(t_ns);
  script_topside(t_ns);
  if (sync) {
    emit_sync(t_ns, step_index);
  }
}

void SimCanNode::release_pending(TimeNs t_ns) {
  std::size_t sent = 0;
  while (sent < pending_count_ && pending_[sent].release_ns <= t_ns) {
    if (release_clock_)
      release_clock_(pending_[sent].release_ns);
    send_frame(pending_[sent].frame);
    ++sent;
  }
  if (release_clock_ && sent > 0)
    release_clock_(t_ns);
  if (sent > 0) {
    std::copy(pending_.begin() + static_cast<std::ptrdiff_t>(sent),
              pending_.begin() + static_cast<std::ptrdiff_t>(pending_count_), pending_.begin());
    pending_count_ -= sent;
  }
}

void SimCanNode::emit_heartbeats(TimeNs t_ns) {
  const double t_s = ns_to_s(t_ns);
  while (next_heartbeat_ns_ <= t_ns) {
    next_heartbeat_ns_ += ms_to_ns(cfg_.heartbeat_period_ms);
    if (cfg_.heartbeat_stop_s < 0.0 || t_s < cfg_.heartbeat_stop_s) {
      proto::Heartbeat hb;
      hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kSimulator);
      hb.state = proto::NodeState::kOperational;
      hb.uptime_s = static_cast<std::uint32_t>(t_ns / 1'000'000'000);
      send_now(hb);
    }
    if (cfg_.topside_heartbeat) {
      proto::Heartbeat hb;
      hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kTopside);
      hb.state = proto::NodeState::kOperational;
      hb.uptime_s = static_cast<std::uint32_t>(t_ns / 1'000'000'000);
      send_now(hb);
    }
  }
}

void SimCanNode::emit_telemetry(TimeNs t_ns) {
  while (next_telemetry_ns_ <= t_ns) {
    next_telemetry_ns_ += ms_to_ns(cfg_.thruster_telemetry_period_ms);
    for (std::size_t i = 0; i < geometry_.count(); ++i) {
      proto::ThrusterTelemetry tm;
      tm.thruster = static_cast<std::uint8_t>(i);
      tm.armed = group_armed_[i / proto::kThrustersPerSetpointFrame] && !esc_timed_out_;
      tm.thrust_n = thrust_n_(static_cast<Eigen::Index>(i));
      tm.current_a = std::min(40.95, 0.01 * std::abs(tm.thrust_n));
      tm.fault_flags = esc_timed_out_ ? proto::kEscFaultSetpointTimeout : std::uint8_t{0};
      send_now(tm);
    }
  }
}

void SimCanNode::script_topside(TimeNs t_ns) {
  const double t_s = ns_to_s(t_ns);
  // The scripted topside: arm (a request; the firmware's challenge is confirmed at the next
  // emit), then start. Authenticated and following TimeSync: only once synchronized, so the
  // freshness is firmware time.
  // A command without a reply is resent (lock-step never: the reply comes in the same step);
  // start waits for the arm sequence's replies.
  const bool can_command = !cfg_.authenticated || !following_ || time_synchronized(t_ns);
  const auto launch = [&](proto::CommandCode code, std::uint32_t nonce) {
    in_flight_ = InFlight{true, code, nonce, t_ns, 1};
    send_command(t_ns, code, nonce);
  };
  if (in_flight_.active && can_command && t_ns - in_flight_.sent_ns >= kCommandRetryNs) {
    if (in_flight_.sends >= kCommandSends) {
      in_flight_.active = false;
    } else {
      ++in_flight_.sends;
      in_flight_.sent_ns = t_ns;
      ++counters_.commands_resent;
      send_command(t_ns, in_flight_.code, in_flight_.nonce);
    }
  }
  if (confirm_due_ && can_command) {
    confirm_due_ = false;
    ++counters_.arm_confirms_sent;
    launch(proto::CommandCode::kArmConfirm, challenge_nonce_);
  }
  if (!armed_sent_ && cfg_.arm_at_s >= 0.0 && t_s >= cfg_.arm_at_s && can_command) {
    armed_sent_ = true;
    launch(proto::CommandCode::kArm, 0);
  }
  if (!start_sent_ && cfg_.start_trajectory_at_s >= 0.0 && t_s >= cfg_.start_trajectory_at_s &&
      can_command && !in_flight_.active && !confirm_due_) {
    start_sent_ = true;
    launch(proto::CommandCode::kStartTrajectory, 0);
  }
}

void SimCanNode::emit_sync(TimeNs t_ns, std::uint32_t step_index) {
  proto::Sync s;
  s.step_index = step_index & 0xFFFFFU;
  s.sim_time_ms = static_cast<std::uint32_t>((t_ns + bus_epoch_ns_) / kNsPerMs);
  send_now(s);
  if (cfg_.authenticated) {  // its MAC right behind it (docs/protocol.md, "SyncAuth")
    const std::uint16_t id = proto::data_id(*proto::find_spec(proto::MessageKind::kSync, 0));
    proto::SyncAuth a;
    a.mac = proto::auth::sync_mac(cfg_.mac_key, id, s.step_index, s.sim_time_ms);
    a.sim_time_low_ms = static_cast<std::uint16_t>(s.sim_time_ms & 0xFFFFU);
    send_now(a);
  }
}

std::uint32_t SimCanNode::firmware_time_ms(TimeNs t_ns) const {
  // Lock-step: the firmware's time is the Sync's (bus time); real time: TimeSync's estimate.
  const TimeNs own = own_clock_ns(t_ns);
  const TimeNs fw = time_synchronized(t_ns) ? follower_.to_master_ns(own) : t_ns + bus_epoch_ns_;
  return static_cast<std::uint32_t>(fw / kNsPerMs);
}

void SimCanNode::send_command(TimeNs t_ns, proto::CommandCode code, std::uint32_t nonce) {
  if (code == proto::CommandCode::kArm) {
    arm_requested_ = true;  // its challenge, and only its, is confirmed
  }
  proto::Command c{code, 0, 0, 0, 0};
  if (!cfg_.authenticated) {
    c.auth = code == proto::CommandCode::kArmConfirm ? nonce : 0U;
    send_now(c);
    return;
  }
  // Freshness: firmware time in ms, strictly increasing per command.
  std::uint32_t fv = firmware_time_ms(t_ns);
  if (freshness_used_ && static_cast<std::int32_t>(fv - last_freshness_ms_) <= 0) {
    fv = last_freshness_ms_ + 1U;
  }
  freshness_used_ = true;
  last_freshness_ms_ = fv;
  const std::uint16_t id = proto::data_id(*proto::find_spec(proto::MessageKind::kCommand, 0));
  c.freshness = static_cast<std::uint16_t>(fv % proto::auth::kFreshnessModulo);
  c.auth = proto::auth::command_mac(cfg_.mac_key, id, static_cast<std::uint8_t>(code), c.controller,
                                    c.trajectory_id, fv,
                                    code == proto::CommandCode::kArmConfirm ? nonce : 0U);
  send_now(c);
}

void SimCanNode::on_setpoints(const proto::ThrusterSetpoints& sp, TimeNs t_ns) {
  if (sp.group < vehicle::kSetpointFrames) {
    ++counters_.setpoint_frames;
    for (std::size_t i = 0; i < proto::kThrustersPerSetpointFrame; ++i) {
      const std::size_t t = std::size_t{sp.group} * proto::kThrustersPerSetpointFrame + i;
      if (t < setpoint_n_.size()) {
        setpoint_n_[t] = sp.thrust_n[i];
      }
    }
    group_armed_[sp.group] = sp.armed;
    group_rx_ns_[sp.group] = t_ns;
    group_seen_[sp.group] = true;
  }
}

void SimCanNode::on_command_reply(const proto::CommandReply& cr, TimeNs t_ns) {
  if (in_flight_.active && cr.command == in_flight_.code) {
    in_flight_.active = false;
  }
  // An arm request refused while a trigger is active (real time: the sensors not yet
  // trusted) is asked again, as an operator would, kArmAttempts times at most.
  if (cr.command == proto::CommandCode::kArm && cr.outcome != proto::CommandOutcome::kChallenge) {
    arm_requested_ = false;  // answered: a refusal closes the request
  }
  if (cr.command == proto::CommandCode::kArm &&
      cr.outcome == proto::CommandOutcome::kRefusedUnhealthy && ++arm_refusals_ < kArmAttempts) {
    in_flight_ = InFlight{true, proto::CommandCode::kArm, 0, t_ns, 1};
  }
  // Only a challenge to this node's own scripted arm request is confirmed: one this topside
  // did not send (another console's, or a stray frame's; with the scripted topside off, the
  // operator's console confirms its own) is counted and never confirmed, else the second
  // confirm would be refused as a repeated Command counter (docs/deploy.md, "3.
  // Hardware-in-the-loop bench").
  if (cr.command == proto::CommandCode::kArm && cr.outcome == proto::CommandOutcome::kChallenge) {
    if (arm_requested_) {
      arm_requested_ = false;
      confirm_due_ = true;
      challenge_nonce_ = cr.nonce;
    } else {
      ++counters_.challenges_ignored;
    }
  } else if (cr.outcome != proto::CommandOutcome::kAccepted) {
    ++counters_.commands_refused;
  }
}

bool SimCanNode::receive(TimeNs t_ns, std::uint32_t expect_step) {
  bool done = false;
  hal::RxFrame rx;
  while (bus_.receive(rx)) {
    const proto::AnyDecoded d = receiver_.accept(rx.frame);
    if (!d.ok()) {
      ++counters_.rx_rejected;
      continue;
    }
    if (const auto* sp = std::get_if<proto::ThrusterSetpoints>(&d.msg)) {
      on_setpoints(*sp, t_ns);
    } else if (const auto* ts = std::get_if<proto::TimeSync>(&d.msg)) {
      on_time_sync(*ts, rx.timestamp_ns);
    } else if (const auto* cr = std::get_if<proto::CommandReply>(&d.msg)) {
      on_command_reply(*cr, t_ns);
    } else if (const auto* st = std::get_if<proto::ControllerStatus>(&d.msg)) {
      fw_mode_ = static_cast<std::uint8_t>(st->mode);
      if (st->step_index == (expect_step & 0xFFFFFU)) {
        done = true;
      }
    }
  }
  return done;
}

void SimCanNode::advance_to(TimeNs t_end_ns) {
  // Each thruster is an exact first-order lag under the setpoint held over the tick: the plant
  // is driven by the tick's mean thrust, the ESC reports the thrust at the tick's end. (Driving
  // it by the end value led the true lag by half a tick, which a large setpoint lead turns into
  // a 15-20 % error in the identified time constant.)
  const double tau_s = cfg_.thruster_time_constant_s;
  const double decay = std::exp(-ns_to_s(tick_ns_) / tau_s);
  const double start_weight = tau_s / ns_to_s(tick_ns_) * (1.0 - decay);
  const TimeNs timeout_ns = ms_to_ns(cfg_.esc_setpoint_timeout_ms);
  while (t_ns_ + tick_ns_ <= t_end_ns) {
    bool timed_out = false;
    for (Eigen::Index i = 0; i < thrust_n_.size(); ++i) {
      const auto g = static_cast<std::size_t>(i) / proto::kThrustersPerSetpointFrame;
      const bool fresh = group_seen_[g] && t_ns_ - group_rx_ns_[g] <= timeout_ns;
      timed_out = timed_out || (group_seen_[g] && !fresh);
      const double max_n = geometry_.config().thrusters[static_cast<std::size_t>(i)].max_thrust_n;
      const double cmd = fresh && group_armed_[g]
                             ? std::clamp(setpoint_n_[static_cast<std::size_t>(i)], -max_n, max_n)
                             : 0.0;
      mean_thrust_n_(i) = cmd + (thrust_n_(i) - cmd) * start_weight;
      thrust_n_(i) = cmd + (thrust_n_(i) - cmd) * decay;
    }
    esc_timed_out_ = timed_out;
    if (timed_out)
      ++counters_.esc_timeouts;
    const Vec4 force = geometry_.matrix() * mean_thrust_n_;
    last_force_ = force;
    const Eigen::Vector3d a_start = free_acceleration();
    plant_.advance(force, ns_to_s(t_ns_), ns_to_s(tick_ns_));
    t_ns_ += tick_ns_;
    ++counters_.ticks;
    // Bias drift: a random walk per tick.
    const double sqrt_tick = std::sqrt(ns_to_s(tick_ns_));
    for (Eigen::Index i = 0; i < 3; ++i) {
      accel_bias_m_s2_(i) += cfg_.accel_bias_walk_m_s2_rt_s * sqrt_tick * gauss_(rng_);
    }
    yaw_rate_bias_rad_s_ += cfg_.yaw_rate_bias_walk_rad_s_rt_s * sqrt_tick * gauss_(rng_);
    record_velocity();
    // The tick's mean free acceleration: the mean of its start and end values under its force.
    const Eigen::Vector3d a_end = free_acceleration();
    accel_sum_ += 0.5 * (a_start + a_end);
    ++accel_ticks_;
    sample_sensors(t_ns_);
  }
}

}  // namespace auv::sim::can_node
