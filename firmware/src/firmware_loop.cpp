#include "auv/firmware/firmware_loop.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <type_traits>
#include <variant>

#include "auv/control/reference.hpp"

namespace auv::firmware {
namespace {

namespace proto = hal::proto;

constexpr TimeNs kWrapMs = proto::kSampleTimeModulo_ms;

TimeNs ms_to_ns(double ms) {
  return static_cast<TimeNs>(std::llround(ms * 1e6));
}

proto::VehicleMode wire_mode(Mode mode, bool tracking) {
  switch (mode) {
    case Mode::kDisarmed:
      return proto::VehicleMode::kDisarmed;
    case Mode::kArmed:
      return tracking ? proto::VehicleMode::kTracking : proto::VehicleMode::kArmedHold;
    case Mode::kFailsafe:
      return proto::VehicleMode::kFailsafe;
  }
  return proto::VehicleMode::kInit;
}

std::uint16_t saturate_u16(std::uint64_t v) {
  return static_cast<std::uint16_t>(std::min<std::uint64_t>(v, 0xFFFFU));
}

// ns to whole us, rounded, saturated to 0..65535 (the encoder then saturates to the signal's
// range and counts it in encode_clamped).
std::uint16_t ns_to_us_saturated(double ns) {
  if (!(ns > 0.0)) {
    return 0;
  }
  const double us = ns / 1000.0 + 0.5;
  return us >= 65535.0 ? std::uint16_t{0xFFFF} : static_cast<std::uint16_t>(us);
}

}  // namespace

TimeNs unwrap_sample_time(std::uint16_t sample_time_ms, TimeNs now_ns) {
  const TimeNs now_ms = now_ns / kNsPerMs;
  const TimeNs low = static_cast<TimeNs>(sample_time_ms % kWrapMs);
  TimeNs back_ms = (now_ms - low) % kWrapMs;
  if (back_ms < 0) {
    back_ms += kWrapMs;
  }
  return (now_ms - back_ms) * kNsPerMs;
}

FirmwareLoop::FirmwareLoop(const FirmwareConfig& cfg, hal::CanBus& bus)
    : cfg_(cfg),
      bus_(bus),
      receiver_(proto::LinkReceiverConfig{kMaxCounterDelta, true}),
      front_end_(cfg.sensors),
      time_base_(cfg.time, cfg.sensors.timeout_ms),
      authority_(cfg.authority),
      controller_(cfg.controller),
      allocator_(cfg.allocation),
      thruster_model_(cfg.thruster_model, allocator_, cfg.loop.period_ms * 1e-3),
      pending_controller_(cfg.controller.kind) {}

PollResult FirmwareLoop::poll(bool stop_at_sync) {
  PollResult result;
  hal::RxFrame rx;
  while (result.frames < kMaxFramesPerPoll && bus_.receive(rx)) {
    ++result.frames;
    ++counters_.frames_read;
    const proto::AnyDecoded d = receiver_.accept(rx.frame);
    if (!d.ok()) {
      if (d.reason == proto::RejectReason::kRepeatedCounter &&
          d.spec->kind == proto::MessageKind::kCommand) {
        authority_.count_duplicate();
      }
      continue;
    }
    // Authenticated mode: a Sync counts only once the SyncAuth after it verified it.
    const proto::Sync* sync = std::get_if<proto::Sync>(&d.msg);
    proto::Sync verified_sync;
    if (authority_.authenticated() && sync != nullptr) {
      authority_.hold_sync(*sync);
      continue;
    }
    if (const auto* sa = std::get_if<proto::SyncAuth>(&d.msg); sa && authority_.authenticated()) {
      if (!authority_.release_sync(*sa, verified_sync)) {
        continue;  // counted
      }
      sync = &verified_sync;
    }
    if (sync != nullptr) {
      const TimeNs t_ns = static_cast<TimeNs>(sync->sim_time_ms) * kNsPerMs;
      if (!accept_sync(t_ns)) {
        continue;  // counted; a stray or replayed Sync never starts a step
      }
      result.sync = true;
      result.sync_time_ns = t_ns;
      result.sync_step_index = sync->step_index;
      if (stop_at_sync) {
        break;
      }
      continue;
    }
    const bool wanted = std::holds_alternative<proto::Command>(d.msg) ||
                        std::holds_alternative<proto::Ahrs>(d.msg) ||
                        std::holds_alternative<proto::AhrsMotion>(d.msg) ||
                        std::holds_alternative<proto::ThrusterTelemetry>(d.msg) ||
                        std::holds_alternative<proto::PressureDepth>(d.msg) ||
                        std::holds_alternative<proto::DvlVelocity>(d.msg) ||
                        std::holds_alternative<proto::PositionFix>(d.msg) ||
                        std::holds_alternative<proto::Heartbeat>(d.msg);
    if (!wanted) {
      ++counters_.frames_ignored;
      continue;
    }
    if (const auto* cmd = std::get_if<proto::Command>(&d.msg)) {
      // Commands have their own slots: a burst of sensor frames never drops an arm or a disarm.
      if (commands_queued_ == commands_.size()) {
        ++counters_.queue_overflows;
      } else {
        commands_[commands_queued_++] = *cmd;
      }
      continue;
    }
    if (queued_ == queue_.size()) {
      ++counters_.queue_overflows;
      continue;
    }
    // Lock-step: frames belong to the step of the Sync that closes the batch, whatever clock the
    // bus stamped them with (a SocketCAN bus stamps host time, not the simulation's), unless the
    // bus stamps simulated time (the one-process run's in-process bus: set_lockstep_bus_stamps).
    queue_[queued_++] =
        Queued{d.msg, stop_at_sync && !lockstep_bus_stamps_ ? kStepTimeNs : rx.timestamp_ns};
  }
  return result;
}

bool FirmwareLoop::accept_sync(TimeNs t_ns) {
  const TimeNs period_ns = ms_to_ns(cfg_.loop.period_ms);
  // The advance from the previous accepted (or candidate) Sync that counts as "one step later":
  // at least half a period, at most kMaxSyncGapPeriods periods (a few lost Sync frames).
  const auto plausible_after = [&](TimeNs from_ns) {
    const TimeNs d = t_ns - from_ns;
    return d >= period_ns / 2 && d <= kMaxSyncGapPeriods * period_ns + period_ns / 2;
  };
  if (!sync_seen_ || plausible_after(last_sync_ns_)) {
    sync_seen_ = true;
    last_sync_ns_ = t_ns;
    sync_candidates_ = 0;
    return true;
  }
  // A new time base (a restarted simulator) is taken after kSyncReanchorCount consecutive
  // rejected Syncs that advance from one another by a step each; one stray frame never is.
  if (sync_candidates_ > 0 && plausible_after(sync_candidate_ns_)) {
    ++sync_candidates_;
  } else {
    sync_candidates_ = 1;
  }
  sync_candidate_ns_ = t_ns;
  if (sync_candidates_ >= kSyncReanchorCount) {
    ++counters_.sync_reanchors;
    last_sync_ns_ = t_ns;
    sync_candidates_ = 0;
    time_base_restart_ = true;  // the next step forgets everything stamped in the old time base
    return true;
  }
  ++counters_.sync_rejected;
  return false;
}

void FirmwareLoop::apply_message(const Queued& q, TimeNs now_ns) {
  const proto::AnyMessage& msg = q.msg;
  // Sample time on the firmware's clock, per the sensor's [time] stamp source (time_base.hpp).
  const TimeNs rx_ns = q.rx_time_ns == kStepTimeNs ? now_ns : q.rx_time_ns;
  const auto stamp = [&](SensorId sensor, std::uint16_t sample_time_ms) {
    return time_base_.sample_time(sensor, sample_time_ms, rx_ns, now_ns);
  };
  if (const auto* m = std::get_if<proto::Ahrs>(&msg)) {
    front_end_.on_ahrs(
        {stamp(SensorId::kAhrs, m->sample_time_ms), m->heading_rad, m->yaw_rate_rad_s, m->valid});
  } else if (const auto* am = std::get_if<proto::AhrsMotion>(&msg)) {
    // A value at the signal's range limit was clipped by its sender: not a measurement.
    constexpr double kClipM_s2 =
        proto::tables::kAhrsMotion[2].max - 0.5 * proto::tables::kAhrsMotion[2].factor;
    bool clipped = false;
    for (const double a : am->accel_m_s2) {
      clipped = clipped || std::abs(a) >= kClipM_s2;
    }
    front_end_.on_ahrs_motion({stamp(SensorId::kAhrs, am->sample_time_ms), am->accel_m_s2[0],
                               am->accel_m_s2[1], am->accel_m_s2[2], am->valid && !clipped});
  } else if (const auto* tt = std::get_if<proto::ThrusterTelemetry>(&msg)) {
    // Reception time on the step's clock (rx_ns above: lock-step over SocketCAN the step's time;
    // the one-process bus's stamps are bus time; real time both are CLOCK_MONOTONIC).
    thruster_model_.on_telemetry(tt->thruster, tt->thrust_n, tt->armed, std::min(rx_ns, now_ns));
  } else if (const auto* d = std::get_if<proto::PressureDepth>(&msg)) {
    front_end_.on_depth({stamp(SensorId::kDepth, d->sample_time_ms), d->depth_m, d->valid});
  } else if (const auto* v = std::get_if<proto::DvlVelocity>(&msg)) {
    // A component at the signal's range limit (-4.096 or +4.094 m/s) was clipped by its sender.
    constexpr double kLowM_s =
        proto::tables::kDvlVelocity[2].min + 0.5 * proto::tables::kDvlVelocity[2].factor;
    constexpr double kHighM_s =
        proto::tables::kDvlVelocity[2].max - 0.5 * proto::tables::kDvlVelocity[2].factor;
    bool clipped = false;
    for (const double c : {v->u_m_s, v->v_m_s, v->w_m_s}) {
      clipped = clipped || c <= kLowM_s || c >= kHighM_s;
    }
    front_end_.on_dvl({stamp(SensorId::kDvl, v->sample_time_ms), v->u_m_s, v->v_m_s, v->w_m_s,
                       v->bottom_lock, clipped});
  } else if (const auto* p = std::get_if<proto::PositionFix>(&msg)) {
    front_end_.on_position(
        {stamp(SensorId::kPosition, p->sample_time_ms), p->x_m, p->y_m, p->valid});
  } else if (const auto* h = std::get_if<proto::Heartbeat>(&msg)) {
    if (h->node_id == static_cast<std::uint8_t>(proto::NodeId::kSimulator)) {
      simulator_heartbeat_ns_ = now_ns;
      simulator_seen_ = true;
    } else if (h->node_id == static_cast<std::uint8_t>(proto::NodeId::kTopside)) {
      topside_heartbeat_ns_ = now_ns;
      topside_seen_ = true;
    }
  }
}

void FirmwareLoop::handle_command(const proto::Command& cmd, TimeNs now_ns) {
  // Authority first (MAC, freshness, the arm handshake), then the mode manager; every Command
  // gets a CommandReply with its outcome (at most CommandAuthority::kMaxRepliesPerStep a step).
  proto::CommandReply reply;
  reply.command = cmd.command;
  reply.causes = static_cast<std::uint8_t>(modes_.active_causes() & 0x0FU);
  const auto finish = [&](proto::CommandOutcome outcome) {
    reply.outcome = outcome;
    authority_.record(outcome);
    if (authority_.reply_allowed(now_ns)) {
      send_message(reply);
    }
  };
  const auto refused = [](CommandResult r) {
    switch (r) {
      case CommandResult::kRejectedUnhealthy:
        return proto::CommandOutcome::kRefusedUnhealthy;
      case CommandResult::kRejectedFailsafe:
        return proto::CommandOutcome::kRefusedFailsafe;
      case CommandResult::kRejectedWrongMode:
      case CommandResult::kAccepted:
        break;
    }
    return proto::CommandOutcome::kRefusedWrongMode;
  };
  const AdmitResult admitted = authority_.admit(cmd, now_ns);
  if (admitted.action == Admission::kRefuse) {
    finish(admitted.outcome);
    return;
  }
  if (admitted.action == Admission::kArmRequest) {
    const CommandResult r = modes_.request_arm();
    if (r != CommandResult::kAccepted) {
      finish(refused(r));
      return;
    }
    reply.nonce = authority_.open_challenge(now_ns);
    reply.validity_ms = authority_.validity_ms();
    finish(proto::CommandOutcome::kChallenge);
    return;
  }
  Command c;
  switch (cmd.command) {
    case proto::CommandCode::kArm:  // a request: handled above
    case proto::CommandCode::kArmConfirm:
      c.kind = CommandKind::kArm;
      break;
    case proto::CommandCode::kDisarm:
      c.kind = CommandKind::kDisarm;
      authority_.count_disarm();
      break;
    case proto::CommandCode::kSelectController:
      c.kind = CommandKind::kSelectController;
      // Every control::ControllerKind (ids 0..5, contiguous) can be selected over CAN.
      if (cmd.controller >= std::size(control::kAllControllerKinds)) {
        ++counters_.bad_controller_id;
        finish(proto::CommandOutcome::kBadArgument);
        return;
      }
      c.controller = static_cast<control::ControllerKind>(cmd.controller);
      break;
    case proto::CommandCode::kStartTrajectory:
      if (cmd.trajectory_id != 0) {
        ++counters_.bad_trajectory_id;
        finish(proto::CommandOutcome::kBadArgument);
        return;
      }
      c.kind = CommandKind::kStartTrajectory;
      break;
    case proto::CommandCode::kHold:
      c.kind = CommandKind::kHold;
      authority_.count_hold();
      break;
  }
  const Mode before = modes_.mode();
  const CommandResult result = modes_.command(c);
  if (result != CommandResult::kAccepted) {
    finish(refused(result));
    return;
  }
  finish(proto::CommandOutcome::kAccepted);
  switch (c.kind) {
    case CommandKind::kArm:
      if (before != Mode::kArmed) {
        controller_.reset();
        tracking_ = false;
        hold_pose_ = last_.estimate.pose;
      }
      break;
    case CommandKind::kDisarm:
      tracking_ = false;
      break;
    case CommandKind::kSelectController:
      (void)modes_.take_controller_select(pending_controller_);
      controller_change_ = true;
      break;
    case CommandKind::kStartTrajectory:
      (void)modes_.take_trajectory_start();
      controller_.reset();
      tracking_ = true;
      trajectory_start_ns_ = now_ns;
      break;
    case CommandKind::kHold:
      tracking_ = false;
      hold_pose_ = last_.estimate.pose;
      break;
  }
}

control::Vec4 FirmwareLoop::hold_depth_force() const {
  const FailsafeConfig& f = cfg_.failsafe;
  const double error_m = failsafe_depth_m_ - last_.estimate.pose(control::kDofZ);
  const double f_w =
      f.hold_depth_kp_n_per_m * error_m - f.hold_depth_kd_n_s_per_m * front_end_.depth_rate_m_s();
  return control::Vec4(0.0, 0.0,
                       std::clamp(f_w, -f.hold_depth_max_force_n, f.hold_depth_max_force_n), 0.0);
}

void FirmwareLoop::restart_time_base(TimeNs now_ns) {
  // Every time this loop remembers belongs to the old time base: samples (their ages would be
  // negative or huge), heartbeats, telemetry, the TimeSync schedule. The sensors are missing
  // again, so an armed vehicle enters the failsafe this step and cannot be re-armed until fresh
  // samples of the new time base are trusted.
  front_end_.reset();
  thruster_model_.reset();
  time_base_ = TimeBase(cfg_.time, cfg_.sensors.timeout_ms);
  topside_seen_ = false;
  simulator_seen_ = false;
  heartbeat_sent_ = false;
  start_ns_ = now_ns;
  tracking_ = false;
  previous_failed_mask_ = 0;
}

void FirmwareLoop::step(TimeNs now_ns, std::uint32_t step_index) {
  step_index_ = step_index;
  if (!started_) {
    started_ = true;
    start_ns_ = now_ns;
  }
  if (time_base_restart_) {
    time_base_restart_ = false;
    restart_time_base(now_ns);
    LoopEvent e;
    e.kind = LoopEventKind::kTimeBaseRestart;
    e.time_ns = 0;
    push_event(e);
  }
  ++counters_.steps;
  last_step_ns_ = now_ns;

  // 1. Inputs: sensor samples and heartbeats first, so commands see this step's health.
  front_end_.begin_step(now_ns);
  for (std::size_t i = 0; i < queued_; ++i) {
    apply_message(queue_[i], now_ns);
  }
  StepReport& r = last_;
  r.estimate = front_end_.estimate(now_ns);
  r.health = front_end_.health(now_ns);
  r.estimate_has_covariance = cfg_.sensors.velocity_policy == VelocityPolicy::kFilter &&
                              front_end_.nav_filter().initialised();
  if (r.estimate_has_covariance) {
    r.estimate_covariance = front_end_.nav_output().covariance;
  }
  const std::uint8_t newly_failed =
      static_cast<std::uint8_t>(r.health.failed_required_mask & ~previous_failed_mask_);
  for (std::uint8_t bits = newly_failed; bits != 0;
       bits = static_cast<std::uint8_t>(bits & (bits - 1))) {
    ++counters_.sensor_failures;
  }
  previous_failed_mask_ = r.health.failed_required_mask;

  const HeartbeatConfig& hb = cfg_.heartbeat;
  StepVerdict verdict;
  verdict.sensors_ok = r.health.healthy();
  verdict.finite_ok = r.estimate.pose.allFinite() && r.estimate.body_vel.allFinite();
  if (!verdict.finite_ok) {
    ++counters_.non_finite;
  }
  verdict.simulator_heartbeat_ok =
      !hb.require_simulator ||
      (simulator_seen_ && now_ns - simulator_heartbeat_ns_ <= ms_to_ns(hb.simulator_timeout_ms));
  verdict.topside_heartbeat_ok =
      !hb.require_topside ||
      (topside_seen_ && now_ns - topside_heartbeat_ns_ <= ms_to_ns(hb.topside_timeout_ms));
  modes_.update(verdict);

  for (std::size_t i = 0; i < commands_queued_; ++i) {
    handle_command(commands_[i], now_ns);
  }
  commands_queued_ = 0;
  queued_ = 0;
  if (controller_change_ && modes_.mode() == Mode::kDisarmed) {
    control::ControllerConfig c = cfg_.controller;
    c.kind = pending_controller_;
    controller_ = control::TrackingController(c);
    controller_change_ = false;
  }

  // 2. Control: reference, controller, allocation.
  if (modes_.mode() == Mode::kArmed) {
    if (tracking_) {
      const double t_s = static_cast<double>(now_ns - trajectory_start_ns_) * 1e-9;
      r.reference = control::sample_trajectory(cfg_.trajectory, t_s);
    } else {
      r.reference = control::ReferenceSample{};
      r.reference.pos = hold_pose_;
    }
    r.control = controller_.update(r.reference, r.estimate);
    r.requested = r.control.force;
    r.allocation = allocator_.allocate(r.requested);
    if (!r.control.valid || !r.allocation.valid) {
      ++counters_.non_finite;
      StepVerdict bad = verdict;
      bad.finite_ok = false;
      modes_.update(bad);
    } else {
      controller_.report_applied(r.allocation.achieved);
    }
  }
  const Mode mode = modes_.mode();
  if (mode == Mode::kFailsafe && previous_mode_ != Mode::kFailsafe) {
    failsafe_depth_m_ = r.estimate.pose(control::kDofZ);
  }
  bool armed_out = false;
  if (mode == Mode::kArmed) {
    armed_out = true;
  } else if (mode == Mode::kFailsafe) {
    ++counters_.failsafe_steps;
    r.control = control::ControlOutput{};
    const bool depth_usable = usable(r.health.status[static_cast<std::size_t>(SensorId::kDepth)]) &&
                              (modes_.failsafe_causes() & kCauseNonFinite) == 0;
    if (cfg_.failsafe.action == FailsafeAction::kHoldDepth && depth_usable) {
      r.requested = hold_depth_force();
      r.allocation = allocator_.allocate(r.requested);
      armed_out = r.allocation.valid;
    } else {
      r.requested.setZero();
      r.allocation = allocator_.allocate(r.requested);
    }
  } else {
    r.control = control::ControlOutput{};
    r.requested.setZero();
    r.allocation = allocator_.allocate(r.requested);
    tracking_ = false;
  }
  if (!armed_out) {
    r.allocation.thrust_n.setZero();
    r.allocation.achieved.setZero();
  }
  axis_saturated_mask_ = 0;
  for (Eigen::Index i = 0; i < 4; ++i) {
    if (std::abs(r.allocation.achieved(i) - r.requested(i)) > cfg_.controller.windup_tolerance_n) {
      axis_saturated_mask_ = static_cast<std::uint8_t>(axis_saturated_mask_ | (1U << i));
    }
  }
  if (!armed_out) {
    axis_saturated_mask_ = 0;
  }
  // What the thrusters will deliver over the coming period (lag model, ESC telemetry): the force
  // the controller's TDE learns from and the model policy integrates.
  if (mode == Mode::kArmed) {  // the failsafe action's plain setpoints are not led
    r.allocation.thrust_n = thruster_model_.compensate(r.allocation.thrust_n, now_ns);
  }
  r.delivered = thruster_model_.apply(r.allocation.thrust_n, now_ns);
  if (mode == Mode::kArmed && r.control.valid && r.allocation.valid) {
    controller_.report_delivered(r.delivered);
  }
  front_end_.record_applied_force(now_ns, r.delivered);
  r.mode = mode;
  r.tracking = mode == Mode::kArmed && tracking_;
  r.setpoints_armed = armed_out;
  report_events(now_ns, mode);
  previous_mode_ = mode;

  // 3. Outputs: setpoints first (the latency-critical frames), then telemetry.
  send_setpoints(r.allocation, armed_out);
  send_telemetry(now_ns);
}

std::array<std::uint64_t, kRejectCountKinds> FirmwareLoop::reject_totals() const {
  std::array<std::uint64_t, kRejectCountKinds> t{};
  for (std::size_t i = 1; i < proto::kRejectReasonCount; ++i) {
    t[i - 1] = receiver_.rejected(static_cast<proto::RejectReason>(i));
  }
  const auto at = [&](RejectCount c) -> std::uint64_t& { return t[static_cast<std::size_t>(c)]; };
  at(RejectCount::kSync) = counters_.sync_rejected;
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    const SensorCounters& c = front_end_.counters(static_cast<SensorId>(i));
    at(RejectCount::kSampleFuture) += c.rejected_future;
    at(RejectCount::kSampleTooOld) += c.rejected_too_old;
    at(RejectCount::kSampleOutOfOrder) += c.rejected_out_of_order;
    at(RejectCount::kSampleImplausible) += c.rejected_implausible;
  }
  const SensorCounters& m = front_end_.motion_counters();
  at(RejectCount::kSampleFuture) += m.rejected_future;
  at(RejectCount::kSampleTooOld) += m.rejected_too_old;
  at(RejectCount::kSampleOutOfOrder) += m.rejected_out_of_order;
  at(RejectCount::kSampleImplausible) += m.rejected_implausible;
  at(RejectCount::kQueueOverflow) = counters_.queue_overflows;
  at(RejectCount::kCommand) = modes_.counters().commands_rejected + counters_.bad_trajectory_id +
                              counters_.bad_controller_id;
  return t;
}

void FirmwareLoop::report_events(TimeNs now_ns, Mode mode) {
  const TimeNs t_ns = now_ns - start_ns_;
  if (mode != previous_mode_) {
    LoopEvent e;
    e.kind = LoopEventKind::kModeChange;
    e.time_ns = t_ns;
    e.from = previous_mode_;
    e.to = mode;
    e.causes = modes_.failsafe_causes();
    e.failed_sensors = last_.health.failed_required_mask;
    push_event(e);
  }
  // Refused input: at most one summary per kRejectSummaryPeriodNs, only when something new.
  if (reject_reported_ && now_ns >= last_reject_report_ns_ &&
      now_ns - last_reject_report_ns_ < kRejectSummaryPeriodNs) {
    return;
  }
  const std::array<std::uint64_t, kRejectCountKinds> totals = reject_totals();
  LoopEvent e;
  e.kind = LoopEventKind::kRejectSummary;
  e.time_ns = t_ns;
  bool any = false;
  for (std::size_t i = 0; i < kRejectCountKinds; ++i) {
    const std::uint64_t d = totals[i] - reported_rejects_[i];
    e.counts[i] = static_cast<std::uint32_t>(std::min<std::uint64_t>(d, 0xFFFFFFFFU));
    any = any || d != 0;
  }
  if (!any) {
    return;
  }
  reported_rejects_ = totals;
  reject_reported_ = true;
  last_reject_report_ns_ = now_ns;
  push_event(e);
}

void FirmwareLoop::shutdown(StopReason reason) {
  modes_.command(Command{CommandKind::kDisarm});
  tracking_ = false;
  AllocationResult zero = allocator_.allocate(control::Vec4::Zero());
  zero.thrust_n.setZero();
  send_setpoints(zero, false);
  proto::Heartbeat hb;
  hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kFirmware);
  hb.state = proto::NodeState::kStopping;
  hb.uptime_s =
      static_cast<std::uint32_t>(std::max<TimeNs>(last_step_ns_ - start_ns_, 0) / kNsPerS);
  send_message(hb);
  LoopEvent e;
  e.kind = LoopEventKind::kStop;
  e.time_ns = last_step_ns_ - start_ns_;
  e.stop = reason;
  push_event(e);
}

void FirmwareLoop::send(const proto::Encoded& e) {
  if (e.status == proto::EncodeStatus::kNotFinite ||
      e.status == proto::EncodeStatus::kBadInstance) {
    ++counters_.tx_failures;
    return;
  }
  if (e.status == proto::EncodeStatus::kClamped) {
    ++counters_.encode_clamped;
  }
  if (bus_.send(e.frame) != hal::SendResult::kSent) {
    ++counters_.tx_failures;
  }
}

template <typename M>
void FirmwareLoop::send_message(const M& msg) {
  const proto::MessageSpec* spec =
      proto::find_spec(proto::MessageTraits<M>::kKind, proto::MessageTraits<M>::instance(msg));
  std::uint8_t& counter = tx_counter_[spec == nullptr ? 0 : spec->id];
  send(proto::encode(msg, counter));
  counter = static_cast<std::uint8_t>((counter + 1U) % proto::kCounterModulo);
}

void FirmwareLoop::send_setpoints(const AllocationResult& alloc, bool armed) {
  for (std::uint8_t group = 0; group < kSetpointFrames; ++group) {
    proto::ThrusterSetpoints sp;
    sp.group = group;
    sp.armed = armed;
    for (std::size_t i = 0; i < proto::kThrustersPerSetpointFrame; ++i) {
      const auto t = static_cast<Eigen::Index>(group * proto::kThrustersPerSetpointFrame + i);
      sp.thrust_n[i] = t < alloc.thrust_n.size() ? alloc.thrust_n(t) : 0.0;
    }
    send_message(sp);
  }
}

void FirmwareLoop::announce() {
  proto::Heartbeat hb;
  hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kFirmware);
  hb.state = proto::NodeState::kBooting;
  send_message(hb);
}

void FirmwareLoop::send_telemetry(TimeNs now_ns) {
  // First after the setpoints: the TimeSync's time is now_ns, so send it as close to it as we can.
  proto::TimeSync time_sync;
  if (time_base_.time_sync_due(now_ns, time_sync)) {
    const std::uint64_t failures_before = counters_.tx_failures;
    send_message(time_sync);
    time_base_.time_sync_sent(counters_.tx_failures == failures_before);
  }

  const StepReport& r = last_;
  proto::ControllerSigma sigma;
  proto::ControllerError error;
  for (std::size_t i = 0; i < 4; ++i) {
    sigma.sigma[i] = r.control.sigma(static_cast<Eigen::Index>(i));
    error.error[i] = r.control.error(static_cast<Eigen::Index>(i));
  }
  send_message(sigma);
  send_message(error);

  proto::ControllerFaults faults;
  faults.failsafe_reason = static_cast<std::uint8_t>(modes_.failsafe_causes() & 0x0FU);
  faults.overrun_count = static_cast<std::uint16_t>(timing_.overruns & 0xFFFFU);
  faults.rx_reject_count = static_cast<std::uint16_t>(receiver_.rejected_total() & 0xFFFFU);
  faults.stale_sensor_count = static_cast<std::uint8_t>(counters_.sensor_failures & 0xFFU);
  faults.nonfinite_count = static_cast<std::uint8_t>(counters_.non_finite & 0x0FU);
  faults.saturated_mask = axis_saturated_mask_;
  send_message(faults);

  // Due after a period, and also when time ran backwards: the heartbeat never stops.
  if (!heartbeat_sent_ || now_ns < last_heartbeat_sent_ns_ ||
      now_ns - last_heartbeat_sent_ns_ >= ms_to_ns(cfg_.heartbeat.period_ms)) {
    heartbeat_sent_ = true;
    last_heartbeat_sent_ns_ = now_ns;
    proto::Heartbeat hb;
    hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kFirmware);
    hb.state =
        r.mode == Mode::kFailsafe ? proto::NodeState::kDegraded : proto::NodeState::kOperational;
    hb.uptime_s = static_cast<std::uint32_t>(std::max<TimeNs>(now_ns - start_ns_, 0) / kNsPerS);
    hb.health = r.mode == Mode::kFailsafe ? proto::Health::kError
                : r.health.healthy()      ? proto::Health::kOk
                                          : proto::Health::kWarning;
    const hal::BusStats bs = bus_.stats();
    hb.rx_error_count = static_cast<std::uint8_t>(
        std::min<std::uint64_t>(bs.rx_errors + bs.rx_drops + receiver_.rejected_total(), 255U));
    hb.tx_error_count = static_cast<std::uint8_t>(
        std::min<std::uint64_t>(bs.tx_errors + bs.tx_no_space + counters_.tx_failures, 255U));
    send_message(hb);

    // The scheduler's statistics as last handed over by set_timing() (jitter is 0 in
    // lock-step, which has no deadlines).
    proto::LoopTiming timing;
    timing.jitter_mean_us = ns_to_us_saturated(timing_.jitter_mean_ns);
    timing.compute_mean_us = ns_to_us_saturated(timing_.compute_mean_ns);
    timing.jitter_max_us = ns_to_us_saturated(static_cast<double>(timing_.jitter_max_ns));
    timing.compute_max_us = ns_to_us_saturated(static_cast<double>(timing_.compute_max_ns));
    send_message(timing);
  }

  // Last: the lock-step simulator takes ControllerStatus as "this step is complete".
  proto::ControllerStatus status;
  status.mode = wire_mode(r.mode, r.tracking);
  status.controller = static_cast<std::uint8_t>(controller_.kind());
  status.trajectory_id = 0;
  status.step_index = step_index_ & 0xFFFFFU;
  status.loop_time_us = saturate_u16(static_cast<std::uint64_t>(timing_.last_compute_ns / 1000));
  send_message(status);
}

}  // namespace auv::firmware
