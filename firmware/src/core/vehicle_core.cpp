#include "auv/firmware/core/vehicle_core.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <type_traits>

#include "auv/control/reference.hpp"

namespace auv::firmware {
namespace {

namespace proto = auv::proto;
using hal::ms_to_ns;

proto::CommandOutcome refused_outcome(CommandResult r) {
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
}

}  // namespace

std::uint8_t axis_saturation_mask(const control::Vec4& requested, const control::Vec4& achieved,
                                  double tolerance_n) {
  std::uint8_t mask = 0;
  for (Eigen::Index i = 0; i < 4; ++i) {
    if (std::abs(achieved(i) - requested(i)) > tolerance_n) {
      mask = static_cast<std::uint8_t>(mask | (1U << i));
    }
  }
  return mask;
}

VehicleCore::VehicleCore(const FirmwareConfig& cfg)
    : cfg_(cfg),
      front_end_(cfg.sensors),
      authority_(cfg.authority),
      controller_(cfg.controller),
      allocator_(cfg.allocation),
      thruster_model_(cfg.thruster_model, allocator_, cfg.loop.period_ms * 1e-3),
      pending_controller_(cfg.controller.kind) {
  out_.thrust_n.setZero(static_cast<Eigen::Index>(allocator_.count()));
}

const CoreOutputs& VehicleCore::step(const CoreInputs& in, TimeNs now_ns) {
  if (!started_) {
    started_ = true;
    start_ns_ = now_ns;
  }
  // 1. Ingest: a new time base first, then the samples in arrival order.
  if (in.time_base_restart) {
    restart_time_base(now_ns);
    LoopEvent e;
    e.kind = LoopEventKind::kTimeBaseRestart;
    e.time_ns = 0;
    push_event(e);
  }
  ++counters_.steps;
  const TimeNs step_ns = counters_.steps > 1 ? std::max<TimeNs>(now_ns - last_step_ns_, 0) : 0;
  last_step_ns_ = now_ns;
  out_.reply_count = 0;
  front_end_.begin_step(now_ns);
  for (std::size_t i = 0; i < in.sample_count; ++i) {
    ingest(in.samples[i], now_ns);
  }

  // 2. Estimate.
  estimate(now_ns);

  // 3. Decide the mode: the step's triggers, then the commands (which see this step's verdict).
  modes_.update(verdict(now_ns, in));
  for (std::size_t i = 0; i < in.command_count; ++i) {
    handle_command(in.commands[i], now_ns);
  }
  if (controller_change_ && modes_.mode() == Mode::kDisarmed) {
    control::ControllerConfig c = cfg_.controller;
    c.kind = pending_controller_;
    controller_ = control::TrackingController(c);
    controller_change_ = false;
  }
  apply_uncertainty_policy(now_ns, step_ns);

  // 4. One force.
  StepReport& r = last_;
  r.force = choose_force(now_ns, in.time_hold);
  const Mode mode = modes_.mode();

  // 5. Allocate it, once, and model what the thrusters deliver.
  const bool armed_out = allocate_and_deliver(now_ns);
  r.mode = mode;
  r.tracking = mode == Mode::kArmed && tracking_ && r.force != ForceSource::kHeld;
  r.setpoints_armed = armed_out;

  // 6. Publish.
  publish(now_ns, in);
  return out_;
}

void VehicleCore::estimate(TimeNs now_ns) {
  StepReport& r = last_;
  r.estimate = front_end_.estimate(now_ns);
  {
    const NavOutput& nav = front_end_.nav_output();
    thruster_model_.observe_acceleration(
        nav.settled_body_acc, nav.settled_body_vel,
        cfg_.sensors.velocity_policy == VelocityPolicy::kFilter && nav.has_settled_acc, now_ns);
  }
  r.health = front_end_.health(now_ns);
  report_nav_faults(now_ns);
  r.estimate_has_covariance = cfg_.sensors.velocity_policy == VelocityPolicy::kFilter &&
                              front_end_.nav_filter().initialised();
  if (r.estimate_has_covariance) {
    r.estimate_covariance = front_end_.nav_output().covariance;
  }
  const auto newly_failed =
      static_cast<std::uint8_t>(r.health.failed_required_mask & ~previous_failed_mask_);
  for (std::uint8_t bits = newly_failed; bits != 0;
       bits = static_cast<std::uint8_t>(bits & (bits - 1))) {
    ++counters_.sensor_failures;
  }
  previous_failed_mask_ = r.health.failed_required_mask;
}

bool VehicleCore::allocate_and_deliver(TimeNs now_ns) {
  StepReport& r = last_;
  // Only the controller's force and the hold-depth action drive thrusters; a held step keeps the
  // previous step's allocation and setpoints as they were sent.
  if (r.force != ForceSource::kHeld) {
    r.allocation = allocator_.allocate(r.requested);
  }
  const bool controller_force = r.force == ForceSource::kTrack || r.force == ForceSource::kHoldPose;
  if (controller_force) {
    controller_.report_applied(r.allocation.achieved);
  }
  const bool armed_out = controller_force || r.force == ForceSource::kHeld ||
                         (r.force == ForceSource::kHoldDepth && r.allocation.valid);
  if (!armed_out) {
    r.allocation.thrust_n.setZero();
    r.allocation.achieved.setZero();
  }
  out_.saturated_mask = armed_out ? axis_saturation_mask(r.requested, r.allocation.achieved,
                                                         cfg_.controller.windup_tolerance_n)
                                  : std::uint8_t{0};
  // What the thrusters will deliver over the coming period (lag model, ESC telemetry): the force
  // the controller's TDE learns from and the model policy integrates. The failsafe action's
  // plain setpoints are not led.
  if (controller_force) {
    r.allocation.thrust_n = thruster_model_.compensate(r.allocation.thrust_n, now_ns);
  }
  r.delivered = thruster_model_.apply(r.allocation.thrust_n, now_ns);
  if (controller_force) {
    controller_.report_delivered(r.delivered);
  }
  front_end_.record_applied_force(now_ns, r.delivered);
  return armed_out;
}

void VehicleCore::ingest(const CoreSample& s, TimeNs now_ns) {
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, AhrsSample>) {
          front_end_.on_ahrs(v);
        } else if constexpr (std::is_same_v<T, AhrsMotionSample>) {
          front_end_.on_ahrs_motion(v);
        } else if constexpr (std::is_same_v<T, DepthSample>) {
          front_end_.on_depth(v);
        } else if constexpr (std::is_same_v<T, DvlSample>) {
          front_end_.on_dvl(v);
        } else if constexpr (std::is_same_v<T, PositionFix>) {
          front_end_.on_position(v);
        } else if constexpr (std::is_same_v<T, ThrusterTelemetrySample>) {
          thruster_model_.on_telemetry(v.thruster, v.thrust_n, v.armed, std::min(v.rx_ns, now_ns));
        } else if constexpr (std::is_same_v<T, StrayWithdrawal>) {
          if (v.motion && v.contested) {
            front_end_.contest_last_motion(v.time_ns);
          } else if (v.motion) {
            (void)front_end_.withdraw_last_motion(v.time_ns);
          } else if (v.contested) {
            front_end_.contest_last(v.sensor, v.time_ns);
          } else {
            (void)front_end_.withdraw_last(v.sensor, v.time_ns);
          }
        } else {
          static_assert(std::is_same_v<T, HeartbeatSeen>);
          if (v.node == PeerNode::kSimulator) {
            simulator_heartbeat_ns_ = now_ns;
            simulator_seen_ = true;
          } else {
            topside_heartbeat_ns_ = now_ns;
            topside_seen_ = true;
          }
        }
      },
      s);
}

StepVerdict VehicleCore::verdict(TimeNs now_ns, const CoreInputs& in) {
  const StepReport& r = last_;
  const HeartbeatConfig& hb = cfg_.heartbeat;
  StepVerdict v;
  v.sensors_ok = r.health.healthy();
  v.finite_ok = r.estimate.pose.allFinite() && r.estimate.body_vel.allFinite();
  if (!v.finite_ok) {
    ++counters_.non_finite;
  }
  v.simulator_heartbeat_ok =
      !hb.require_simulator ||
      (simulator_seen_ && now_ns - simulator_heartbeat_ns_ <= ms_to_ns(hb.simulator_timeout_ms));
  v.topside_heartbeat_ok =
      !hb.require_topside ||
      (topside_seen_ && now_ns - topside_heartbeat_ns_ <= ms_to_ns(hb.topside_timeout_ms));
  v.time_ok = !in.time_fault;
  v.bus_ok = !in.bus_conflict;
  v.nav_uncertainty_ok =
      !(cfg_.failsafe.uncertainty_policy == UncertaintyPolicy::kSurface &&
        cfg_.sensors.velocity_policy == VelocityPolicy::kFilter &&
        front_end_.nav_filter().initialised() &&
        (modes_.mode() == Mode::kArmed
             ? uncertainty_acting_
             : !(front_end_.nav_output().position_sigma_m <= cfg_.failsafe.uncertainty_bound_m)));
  return v;
}

void VehicleCore::report_nav_faults(TimeNs now_ns) {
  const NavFilter& f = front_end_.nav_filter();
  const NavCounters& n = f.counters();
  if (n.numeric_resets != nav_numeric_resets_seen_) {
    nav_numeric_resets_seen_ = n.numeric_resets;
    LoopEvent e;
    e.kind = LoopEventKind::kNavFault;
    e.time_ns = now_ns - start_ns_;
    e.nav_aid = kNavFaultNumeric;
    push_event(e);
  }
  for (std::size_t a = 0; a < kNavAidCount; ++a) {
    const auto aid = static_cast<NavAid>(a);
    const NavAidState st = f.aid_state(aid);
    if (st != nav_aid_state_seen_[a] && st == NavAidState::kInconsistent) {
      LoopEvent e;
      e.kind = LoopEventKind::kNavFault;
      e.time_ns = now_ns - start_ns_;
      e.nav_aid = static_cast<std::uint8_t>(a);
      e.nav_drift = n.drift_alarms[a] > 0;
      e.value = f.drift_statistic(aid);
      push_event(e);
    }
    nav_aid_state_seen_[a] = st;
  }
}

double VehicleCore::trajectory_time_s(TimeNs now_ns) const {
  return hal::ns_to_s(now_ns - trajectory_start_ns_ - trajectory_lag_ns_);
}

void VehicleCore::apply_uncertainty_policy(TimeNs now_ns, TimeNs step_ns) {
  if (cfg_.sensors.velocity_policy != VelocityPolicy::kFilter) {
    return;
  }
  const NavOutput& nav = front_end_.nav_output();
  ++counters_.nav_health_steps[std::min<std::size_t>(static_cast<std::size_t>(nav.health),
                                                     kNavHealthCount - 1)];
  if (!front_end_.nav_filter().initialised()) {
    return;
  }
  const FailsafeConfig& f = cfg_.failsafe;
  const bool armed = modes_.mode() == Mode::kArmed;
  if (armed) {
    counters_.position_sigma_max_m = std::max(counters_.position_sigma_max_m, nav.position_sigma_m);
  }
  // Hysteresis: above at the bound, below again under 90 % of it (a sigma hovering at the bound
  // is one crossing, not one per step). The policy acts once the sigma has stayed above for
  // uncertainty_persist_ms: a transient (the first seconds after arming on a 1 Hz DVL) is not a
  // navigation loss.
  const bool above = uncertainty_above_ ? !(nav.position_sigma_m <= 0.9 * f.uncertainty_bound_m)
                                        : !(nav.position_sigma_m <= f.uncertainty_bound_m);
  if (above && armed && !uncertainty_above_) {
    uncertainty_above_since_ns_ = now_ns;
  }
  uncertainty_above_ = above && armed;
  const bool acting = uncertainty_above_ &&
                      now_ns - uncertainty_above_since_ns_ >= ms_to_ns(f.uncertainty_persist_ms);
  if (acting && !uncertainty_acting_) {
    ++counters_.uncertainty_triggers;
    if (counters_.uncertainty_first_s < 0.0) {
      counters_.uncertainty_first_s = hal::ns_to_s(now_ns - start_ns_);
    }
    LoopEvent e;
    e.kind = LoopEventKind::kUncertainty;
    e.time_ns = now_ns - start_ns_;
    e.policy = f.uncertainty_policy;
    e.value = nav.position_sigma_m;
    push_event(e);
  }
  uncertainty_acting_ = acting;
  if (!acting) {
    return;
  }
  ++counters_.uncertainty_steps;
  switch (f.uncertainty_policy) {
    case UncertaintyPolicy::kHold:
      if (tracking_) {
        tracking_ = false;
        hold_pose_ = last_.estimate.pose;
      }
      break;
    case UncertaintyPolicy::kSlow:
      if (tracking_) {
        trajectory_lag_ns_ +=
            static_cast<TimeNs>(std::llround((1.0 - f.slow_factor) * static_cast<double>(step_ns)));
      }
      break;
    case UncertaintyPolicy::kNone:
    case UncertaintyPolicy::kSurface:  // the failsafe (verdict), with its ascent in choose_force
      break;
  }
}

ForceSource VehicleCore::choose_force(TimeNs now_ns, bool time_hold) {
  StepReport& r = last_;
  if (modes_.mode() == Mode::kArmed && time_hold && r.requested.allFinite()) {
    // A Sync off the period: the previous step's force (r.requested still holds it) again, the
    // controller not stepped, so nothing is integrated or tracked on this step's time.
    ++counters_.held_steps;
    return ForceSource::kHeld;
  }
  if (modes_.mode() == Mode::kArmed) {
    if (tracking_) {
      r.reference = control::sample_trajectory(cfg_.trajectory, trajectory_time_s(now_ns));
      r.reference.pos.head<3>() += trajectory_anchor_m_;
    } else {
      r.reference = control::ReferenceSample{};
      r.reference.pos = hold_pose_;
    }
    r.control = controller_.update(r.reference, r.estimate);
    r.requested = r.control.force;
    if (r.control.valid && r.control.force.allFinite()) {
      return tracking_ ? ForceSource::kTrack : ForceSource::kHoldPose;
    }
    ++counters_.non_finite;
    (void)modes_.output_fault();  // armed -> failsafe (non-finite); the failsafe's force below
  }
  const Mode mode = modes_.mode();
  r.control = control::ControlOutput{};
  r.requested.setZero();
  if (mode == Mode::kFailsafe) {
    if (previous_mode_ != Mode::kFailsafe) {
      // The surface policy ascends to depth 0; every other cause holds the depth of entry.
      failsafe_depth_m_ = (modes_.failsafe_causes() & kCauseNavUncertainty) != 0
                              ? 0.0
                              : r.estimate.pose(control::kDofZ);
    }
    ++counters_.failsafe_steps;
    // Zero on a non-finite value, and with another firmware on the bus (the ESCs would see two
    // firmwares' setpoints: only disarmed zeros from both are consistent).
    const bool depth_usable =
        usable(r.health.status[static_cast<std::size_t>(SensorId::kDepth)]) &&
        (modes_.failsafe_causes() & (kCauseNonFinite | kCauseBusConflict)) == 0;
    const bool surface = (modes_.failsafe_causes() & kCauseNavUncertainty) != 0;
    if ((cfg_.failsafe.action == FailsafeAction::kHoldDepth || surface) && depth_usable) {
      r.requested = hold_depth_force();
      return ForceSource::kHoldDepth;
    }
    return ForceSource::kZero;
  }
  tracking_ = false;  // disarmed
  return ForceSource::kZero;
}

control::Vec4 VehicleCore::hold_depth_force() const {
  const FailsafeConfig& f = cfg_.failsafe;
  const double error_m = failsafe_depth_m_ - last_.estimate.pose(control::kDofZ);
  const double f_w =
      f.hold_depth_kp_n_per_m * error_m - f.hold_depth_kd_n_s_per_m * front_end_.depth_rate_m_s();
  return control::Vec4(0.0, 0.0,
                       std::clamp(f_w, -f.hold_depth_max_force_n, f.hold_depth_max_force_n), 0.0);
}

void VehicleCore::reply(const proto::CommandReply& r, TimeNs now_ns) {
  authority_.record(r.outcome);
  if (authority_.reply_allowed(now_ns) && out_.reply_count < out_.replies.size()) {
    out_.replies[out_.reply_count++] = r;
  }
}

void VehicleCore::handle_command(const proto::Command& cmd, TimeNs now_ns) {
  // Authority first (MAC, freshness, the arm handshake), then the mode manager; every Command
  // gets a CommandReply with its outcome (at most CommandAuthority::kMaxRepliesPerStep a step).
  proto::CommandReply rep;
  rep.command = cmd.command;
  const std::uint8_t active = modes_.active_causes();
  rep.causes = wire_causes(active);
  const auto finish = [&](proto::CommandOutcome outcome) {
    rep.outcome = outcome;
    reply(rep, now_ns);
  };
  const AdmitResult admitted = authority_.admit(cmd, now_ns);
  if (admitted.action == Admission::kRefuse) {
    finish(admitted.outcome);
    return;
  }
  if (admitted.action == Admission::kArmRequest) {
    const CommandResult res = modes_.request_arm();
    if (res != CommandResult::kAccepted) {
      authority_.cancel_challenge();  // an earlier challenge does not outlive a refusal
      finish(refused_outcome(res));
      return;
    }
    rep.nonce = authority_.open_challenge(now_ns);
    rep.validity_ms = authority_.validity_ms();
    finish(proto::CommandOutcome::kChallenge);
    return;
  }
  Command c;
  if (const auto refused = to_core_command(cmd, c)) {
    finish(*refused);
    return;
  }
  const Mode before = modes_.mode();
  const CommandResult result = modes_.command(c);
  if (result != CommandResult::kAccepted) {
    finish(refused_outcome(result));
    return;
  }
  finish(proto::CommandOutcome::kAccepted);
  on_accepted(c, before, now_ns);
}

std::optional<proto::CommandOutcome> VehicleCore::to_core_command(const proto::Command& cmd,
                                                                  Command& c) {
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
        return proto::CommandOutcome::kBadArgument;
      }
      c.controller = static_cast<control::ControllerKind>(cmd.controller);
      break;
    case proto::CommandCode::kStartTrajectory:
      if (cmd.trajectory_id != 0) {
        ++counters_.bad_trajectory_id;
        return proto::CommandOutcome::kBadArgument;
      }
      c.kind = CommandKind::kStartTrajectory;
      // Relative to the pose at start: the first reference is the estimate plus the trajectory's
      // own start, refused when that is farther than the limit (only while it could be accepted:
      // a disarmed vehicle keeps its wrong-mode refusal).
      if (modes_.mode() == Mode::kArmed &&
          control::sample_trajectory(cfg_.trajectory, 0.0).pos.head<3>().norm() >
              cfg_.failsafe.start_max_distance_m) {
        ++counters_.start_too_far;
        return proto::CommandOutcome::kRefusedTooFar;
      }
      break;
    case proto::CommandCode::kHold:
      c.kind = CommandKind::kHold;
      authority_.count_hold();
      break;
  }
  return std::nullopt;
}

void VehicleCore::on_accepted(const Command& c, Mode before, TimeNs now_ns) {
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
      trajectory_anchor_m_ = last_.estimate.pose.head<3>();
      trajectory_start_ns_ = now_ns;
      trajectory_lag_ns_ = 0;
      break;
    case CommandKind::kHold:
      tracking_ = false;
      hold_pose_ = last_.estimate.pose;
      break;
  }
}

void VehicleCore::restart_time_base(TimeNs now_ns) {
  // Everything the core remembers belongs to the old time base: samples (their ages would be
  // negative or huge), heartbeats, the applied forces. The sensors are missing again, so an armed
  // vehicle enters the failsafe this step and cannot be re-armed until fresh samples of the new
  // time base are trusted.
  const std::array<std::uint64_t, kRejectCountKinds> rejects_before = core_rejects();
  front_end_.reset();
  thruster_model_.reset();
  carry_rejects(rejects_before);  // the refusal totals run on across time bases
  authority_.cancel_challenge();  // a challenge's validity belongs to the old time line
  topside_seen_ = false;
  simulator_seen_ = false;
  start_ns_ = now_ns;
  tracking_ = false;
  previous_failed_mask_ = 0;
}

void VehicleCore::publish(TimeNs now_ns, const CoreInputs& in) {
  const StepReport& r = last_;
  out_.thrust_n = r.allocation.thrust_n;
  out_.armed = r.setpoints_armed;
  out_.mode = r.mode;
  out_.tracking = r.tracking;
  out_.controller = controller_.kind();
  out_.force = r.force;
  out_.failsafe_causes = modes_.failsafe_causes();
  out_.active_causes = modes_.active_causes();
  out_.healthy = r.health.healthy();
  out_.sigma = r.control.sigma;
  out_.error = r.control.error;
  out_.sensor_failures = counters_.sensor_failures;
  out_.non_finite = counters_.non_finite;
  out_.uptime_ns = std::max<TimeNs>(now_ns - start_ns_, 0);
  report_events(now_ns, r.mode, r.tracking, in);
  previous_mode_ = r.mode;
  previous_tracking_ = r.tracking;
}

std::array<std::uint64_t, kRejectCountKinds> VehicleCore::reject_totals(
    const CoreInputs& in) const {
  std::array<std::uint64_t, kRejectCountKinds> t = core_rejects();
  for (std::size_t i = 0; i < kRejectCountKinds; ++i) {
    t[i] += in.link_rejects[i] + carried_rejects_[i];
  }
  return t;
}

void VehicleCore::carry_rejects(const std::array<std::uint64_t, kRejectCountKinds>& before) {
  // What the resets took away (the parts that restart their counters with the time base).
  const std::array<std::uint64_t, kRejectCountKinds> after = core_rejects();
  for (std::size_t i = 0; i < kRejectCountKinds; ++i) {
    carried_rejects_[i] += before[i] > after[i] ? before[i] - after[i] : 0;
  }
}

std::array<std::uint64_t, kRejectCountKinds> VehicleCore::core_rejects() const {
  std::array<std::uint64_t, kRejectCountKinds> t{};
  const auto at = [&](RejectCount c) -> std::uint64_t& { return t[static_cast<std::size_t>(c)]; };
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
  at(RejectCount::kCommand) += modes_.counters().commands_rejected + counters_.bad_trajectory_id +
                               counters_.start_too_far + counters_.bad_controller_id;
  const NavCounters& n = front_end_.nav_filter().counters();
  const auto late = [&](NavAid a) { return n.rejected_late[static_cast<std::size_t>(a)]; };
  at(RejectCount::kFusionTooOldDvl) += late(NavAid::kDvl);
  at(RejectCount::kFusionTooOldPosition) += late(NavAid::kPosition);
  at(RejectCount::kFusionTooOldDepth) += late(NavAid::kDepth);
  at(RejectCount::kFusionTooOldAhrs) += late(NavAid::kHeading) + n.imu_rejected_late;
  for (const std::uint64_t o : n.overflow) {
    at(RejectCount::kFusionRingFull) += o;
  }
  at(RejectCount::kFusionRingFull) += n.imu_overflow;
  const ThrusterModelCounters& tc = thruster_model_.counters();
  at(RejectCount::kThrusterTelemetry) += tc.telemetry_rejected + tc.telemetry_implausible +
                                         tc.telemetry_inconsistent + tc.telemetry_late +
                                         tc.telemetry_ignored;
  return t;
}

void VehicleCore::report_events(TimeNs now_ns, Mode mode, bool tracking, const CoreInputs& in) {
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
  // Within armed: tracking started, or back to holding the pose (hold, or a restart of the
  // trajectory is not a change); leaving armed is the mode change above.
  if (mode == Mode::kArmed && tracking != (previous_mode_ == Mode::kArmed && previous_tracking_)) {
    LoopEvent e;
    e.kind = LoopEventKind::kTracking;
    e.time_ns = t_ns;
    e.tracking = tracking;
    push_event(e);
  }
  report_lag_sources(now_ns, t_ns);
  // Link faults the adapter detected (time rules, bus checks), and thrusters whose telemetry
  // failed (once each).
  for (std::size_t i = 0; i < in.link_fault_count && i < in.link_faults.size(); ++i) {
    LoopEvent lf;
    lf.kind = LoopEventKind::kLinkFault;
    lf.time_ns = t_ns;
    lf.link = in.link_faults[i];
    push_event(lf);
  }
  for (std::size_t k = 0; k < allocator_.count() && k < 8; ++k) {
    const auto bit = static_cast<std::uint8_t>(1U << k);
    if (thruster_model_.telemetry_failed(k) && (reported_failed_thrusters_ & bit) == 0) {
      reported_failed_thrusters_ = static_cast<std::uint8_t>(reported_failed_thrusters_ | bit);
      LoopEvent tf;
      tf.kind = LoopEventKind::kThrusterFailed;
      tf.time_ns = t_ns;
      tf.thruster = static_cast<std::uint8_t>(k);
      push_event(tf);
    }
  }
  report_rejects(now_ns, t_ns, in);
}

void VehicleCore::report_lag_sources(TimeNs now_ns, TimeNs t_ns) {
  // The thruster lag's source (prior, telemetry, acceleration): each change, at most one event
  // per group and second (the latest state is reported once the second has passed).
  for (std::size_t g = 0; g < kLagGroupCount; ++g) {
    const LagEstimate& le = thruster_model_.estimate(static_cast<LagGroup>(g));
    const std::uint8_t source = !le.identified
                                    ? std::uint8_t{0}
                                    : (le.from_acceleration ? std::uint8_t{2} : std::uint8_t{1});
    const bool changed = !lag_reported_[g] || source != reported_lag_source_[g];
    if (!le.has_thrusters || !changed || !(le.tau_s > 0.0) ||
        (lag_reported_[g] && now_ns - lag_event_ns_[g] < kRejectSummaryPeriodNs)) {
      continue;
    }
    LoopEvent le_event;
    le_event.kind = LoopEventKind::kThrusterLag;
    le_event.time_ns = t_ns;
    le_event.lag_group = static_cast<std::uint8_t>(g);
    le_event.lag_source = source;
    le_event.lag_tau_ms = le.tau_s * 1e3;
    le_event.lag_lower_ms = le.lower_s * 1e3;
    le_event.lag_upper_ms = le.upper_s * 1e3;
    le_event.lag_confidence = le.confidence;
    le_event.lag_lead_gain = le.lead_gain;
    push_event(le_event);
    reported_lag_source_[g] = source;
    lag_event_ns_[g] = now_ns;
    lag_reported_[g] = true;
  }
}

void VehicleCore::report_rejects(TimeNs now_ns, TimeNs t_ns, const CoreInputs& in) {
  // Refused input: at most one summary per kRejectSummaryPeriodNs, only when something new.
  if (reject_reported_ && now_ns >= last_reject_report_ns_ &&
      now_ns - last_reject_report_ns_ < kRejectSummaryPeriodNs) {
    return;
  }
  const std::array<std::uint64_t, kRejectCountKinds> totals = reject_totals(in);
  LoopEvent e;
  e.kind = LoopEventKind::kRejectSummary;
  e.time_ns = t_ns;
  bool any = false;
  for (std::size_t i = 0; i < kRejectCountKinds; ++i) {
    // Never negative: a total that went down (it must not) re-bases without a bogus count.
    const std::uint64_t d =
        totals[i] >= reported_rejects_[i] ? totals[i] - reported_rejects_[i] : 0;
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

const CoreOutputs& VehicleCore::shutdown(StopReason reason) {
  modes_.command(Command{CommandKind::kDisarm});
  tracking_ = false;
  out_.thrust_n.setZero(static_cast<Eigen::Index>(allocator_.count()));
  out_.armed = false;
  out_.reply_count = 0;
  out_.mode = modes_.mode();
  out_.tracking = false;
  out_.force = ForceSource::kZero;
  out_.saturated_mask = 0;
  out_.uptime_ns = std::max<TimeNs>(last_step_ns_ - start_ns_, 0);
  LoopEvent e;
  e.kind = LoopEventKind::kStop;
  e.time_ns = last_step_ns_ - start_ns_;
  e.stop = reason;
  push_event(e);
  return out_;
}

}  // namespace auv::firmware
