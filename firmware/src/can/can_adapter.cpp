#include "auv/firmware/can/can_adapter.hpp"

#include <algorithm>
#include <cmath>
#include <variant>

namespace auv::firmware {
namespace {

namespace proto = auv::proto;
using hal::ms_to_ns;

constexpr TimeNs kWrapMs = proto::kSampleTimeModulo_ms;

// The Sync's and SyncAuth's IDs, from the DBC at compile time (no lookup per received frame).
// By index, not pointer: a pointer compared with nullptr is not a constant expression under
// every instrumentation (GCC with AddressSanitizer refuses it).
constexpr std::uint32_t can_id_of(proto::MessageKind kind) {
  const std::size_t i = proto::find_index(kind, 0);
  return i == proto::kNoMessage ? 0U : proto::kMessages[i].id;
}
constexpr std::uint32_t kSyncCanId = can_id_of(proto::MessageKind::kSync);
constexpr std::uint32_t kSyncAuthCanId = can_id_of(proto::MessageKind::kSyncAuth);
static_assert(kSyncCanId != 0U && kSyncAuthCanId != 0U, "the DBC defines Sync and SyncAuth");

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
  const double us = ns / static_cast<double>(hal::kNsPerUs) + 0.5;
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

CanAdapter::CanAdapter(const FirmwareConfig& cfg, hal::CanBus& bus)
    : cfg_(cfg),
      bus_(bus),
      receiver_(proto::LinkReceiverConfig{kMaxCounterDelta, true, true}),
      time_base_(cfg.time, cfg.sensors.timeout_ms),
      core_(cfg) {}

LoopCounters CanAdapter::counters() const {
  const CoreCounters& c = core_.counters();
  LoopCounters out;
  out.steps = c.steps;
  out.frames_read = link_.frames_read;
  out.frames_ignored = link_.frames_ignored;
  out.queue_overflows = link_.queue_overflows;
  out.tx_failures = link_.tx_failures;
  out.encode_clamped = link_.encode_clamped;
  out.sensor_failures = c.sensor_failures;
  out.non_finite = c.non_finite;
  out.bad_trajectory_id = c.bad_trajectory_id;
  out.bad_controller_id = c.bad_controller_id;
  out.failsafe_steps = c.failsafe_steps;
  out.sync_rejected = link_.sync_rejected;
  out.sync_reanchors = link_.sync_reanchors;
  out.sync_irregular = link_.sync_irregular;
  out.sync_conflicts = link_.sync_conflicts;
  out.sync_unexpected = link_.sync_unexpected;
  out.time_faults = link_.time_faults;
  out.own_id_frames = link_.own_id_frames;
  out.foreign_firmware = link_.foreign_firmware;
  out.counter_breaks = link_.counter_breaks;
  out.duplicate_senders = link_.duplicate_senders;
  return out;
}

PollResult CanAdapter::poll(bool stop_at_sync) {
  PollResult result;
  hal::RxFrame rx;
  while (result.frames < kMaxFramesPerPoll && bus_.receive(rx)) {
    ++result.frames;
    ++link_.frames_read;
    const proto::AnyDecoded d = link_check(rx);
    if (!d.ok()) {
      on_refused(rx.frame, d, stop_at_sync);
      continue;
    }
    if (on_decoded(rx, d, stop_at_sync, result)) {
      break;  // lock-step: the Sync that closes the batch
    }
  }
  return result;
}

proto::AnyDecoded CanAdapter::link_check(const hal::RxFrame& rx) {
  // Authenticated mode: a Sync or SyncAuth proves its freshness by its MAC (the Sync's time
  // must increase), so no unverified one may take the rolling counter a genuine one needs.
  const bool mac_proved = core_.link_authority().authenticated() &&
                          (rx.frame.id == kSyncCanId || rx.frame.id == kSyncAuthCanId);
  const std::uint64_t bypassed = receiver_.strays_bypassed();
  const std::uint64_t jumps = receiver_.jumps_bypassed();
  const proto::AnyDecoded d = mac_proved ? receiver_.accept_unsequenced(rx.frame)
                                         : receiver_.accept(rx.frame, rx.timestamp_ns);
  frame_bypassed_ = receiver_.jumps_bypassed() != jumps;
  frame_contested_ = receiver_.strays_bypassed() != bypassed && !frame_bypassed_;
  if (receiver_.strays_bypassed() != bypassed && d.spec != nullptr) {
    // The frame before it broke the sequence: a stray, or a second sender on the ID.
    note_counter_break(static_cast<std::size_t>(d.spec - proto::kMessages.data()), rx.frame.id);
  }
  return d;
}

void CanAdapter::on_refused(const proto::CanFrame& frame, const proto::AnyDecoded& d,
                            bool stop_at_sync) {
  CommandAuthority& authority = core_.link_authority();
  if (d.reason == proto::RejectReason::kRepeatedCounter && d.spec != nullptr &&
      d.spec->kind == proto::MessageKind::kCommand) {
    authority.count_duplicate();
    // The safe direction never depends on the rolling counter (a forged frame can make the
    // operator's next counter look repeated); the queue collapses a true repeat.
    const auto safe = proto::decode<proto::Command>(frame);
    if (safe.ok() && safety_rank(safe.msg.command) > 0) {
      ++link_.safe_counter_bypass;
      queue_command(safe.msg);
    }
  }
  if ((d.reason == proto::RejectReason::kRepeatedCounter ||
       d.reason == proto::RejectReason::kSkippedCounter) &&
      d.spec != nullptr) {
    note_counter_break(static_cast<std::size_t>(d.spec - proto::kMessages.data()), frame.id);
    // A Sync refused for its counter is still a Sync someone sent: with two Sync masters on
    // the bus one of them loses the counter race, and its time line must not go unseen.
    // (Authenticated: only verified Syncs count, so a keyless node cannot raise this.)
    if (d.spec->kind == proto::MessageKind::kSync && stop_at_sync && !authority.authenticated() &&
        sync_seen_) {
      check_refused_sync(frame);
    }
  }
}

void CanAdapter::check_refused_sync(const proto::CanFrame& frame) {
  const proto::AnyDecoded raw = proto::decode_any(frame);
  const auto* rs = std::get_if<proto::Sync>(&raw.msg);
  if (rs == nullptr) {
    return;
  }
  const TimeNs period_ns = ms_to_ns(cfg_.loop.period_ms);
  const TimeNs t_ns = static_cast<TimeNs>(rs->sim_time_ms) * kNsPerMs;
  // One period after the accepted line: that line's own next Sync, lost to a stray frame that
  // broke its counter sequence; anything else is checked as a second line.
  const TimeNs ahead_ns = t_ns - last_sync_ns_;
  const bool own_next = ahead_ns - period_ns <= kSyncIntervalToleranceNs &&
                        period_ns - ahead_ns <= kSyncIntervalToleranceNs;
  if (!own_next) {
    (void)second_line(t_ns);
  }
}

bool CanAdapter::on_decoded(const hal::RxFrame& rx, const proto::AnyDecoded& d, bool stop_at_sync,
                            PollResult& result) {
  if (d.spec != nullptr && d.spec->sender == "Firmware") {
    note_own_id_frame(rx.frame.id);  // never our own send: another firmware
    ++link_.frames_ignored;
    return false;
  }
  // Authenticated mode: a Sync counts only once the SyncAuth after it verified it.
  CommandAuthority& authority = core_.link_authority();
  const proto::Sync* sync = std::get_if<proto::Sync>(&d.msg);
  proto::Sync verified_sync;
  if (authority.authenticated() && sync != nullptr) {
    authority.hold_sync(*sync);
    return false;
  }
  if (const auto* sa = std::get_if<proto::SyncAuth>(&d.msg); sa && authority.authenticated()) {
    if (!authority.release_sync(*sa, verified_sync)) {
      return false;  // counted
    }
    sync = &verified_sync;
  }
  if (sync != nullptr) {
    return on_sync(*sync, stop_at_sync, result);
  }
  if (const auto* cmd = std::get_if<proto::Command>(&d.msg)) {
    // Commands have their own slots: a burst of sensor frames never drops an arm or a disarm,
    // and a burst of commands never drops a disarm or a hold (command_queue.hpp).
    queue_command(*cmd);
    return false;
  }
  Queued q;
  if (!to_input(d.msg, q)) {
    ++link_.frames_ignored;
    return false;
  }
  std::optional<Queued> withdrawal = stray_withdrawal(q);
  const bool retracted = judge_sample_counter(rx.frame, q, !withdrawal.has_value());
  if (retracted) {
    withdrawal.reset();  // too old whatever came before it: the sequence stays with the stray
  }
  if (queued_ + (withdrawal ? 2U : 1U) > queue_.size()) {
    ++link_.queue_overflows;
    track_sample(q, retracted, false);
    return false;
  }
  track_sample(q, retracted, true);
  if (withdrawal) {
    queue_[queued_++] = *withdrawal;
  }
  // Lock-step: frames belong to the step of the Sync that closes the batch, whatever clock the
  // bus stamped them with (a SocketCAN bus stamps host time, not the simulation's), unless the
  // bus stamps simulated time (the one-process run's in-process bus: set_lockstep_bus_stamps).
  q.rx_time_ns = stop_at_sync && !lockstep_bus_stamps_ ? kStepTimeNs : rx.timestamp_ns;
  queue_[queued_++] = q;
  return false;
}

bool CanAdapter::on_sync(const proto::Sync& sync, bool stop_at_sync, PollResult& result) {
  if (!stop_at_sync) {
    // Real time: the firmware's clock is the time; a Sync is a lock-step simulator or a forger
    // on the bus and never moves the time base.
    ++link_.sync_unexpected;
    return false;
  }
  const TimeNs t_ns = static_cast<TimeNs>(sync.sim_time_ms) * kNsPerMs;
  if (!accept_sync(t_ns)) {
    return false;  // counted; a stray or replayed Sync never starts a step
  }
  result.sync = true;
  result.sync_time_ns = t_ns;
  result.sync_step_index = sync.step_index;
  return true;
}

void CanAdapter::queue_command(const proto::Command& cmd) {
  if (commands_.push(cmd) == QueuePush::kOverflow) {
    ++link_.queue_overflows;
  }
}

bool CanAdapter::accept_sync(TimeNs t_ns) {
  const TimeNs period_ns = ms_to_ns(cfg_.loop.period_ms);
  // The advance from the previous accepted (or candidate) Sync that counts as "one step later":
  // at least half a period, at most kMaxSyncGapPeriods periods (a few lost Sync frames).
  const auto plausible_after = [&](TimeNs from_ns) {
    const TimeNs d = t_ns - from_ns;
    return d >= period_ns / 2 && d <= kMaxSyncGapPeriods * period_ns + period_ns / 2;
  };
  if (!sync_seen_ || plausible_after(last_sync_ns_)) {
    if (sync_seen_) {
      const TimeNs d = t_ns - last_sync_ns_;
      if (d - period_ns > kSyncIntervalToleranceNs || period_ns - d > kSyncIntervalToleranceNs) {
        // Off the period: a lost Sync, or a jump. Its step holds (CoreInputs::time_hold); the
        // line it left is remembered, so that line's next Sync is recognised as a second one.
        ++link_.sync_irregular;
        sync_hold_ = true;
        left_line_ns_ = last_sync_ns_;
        left_line_valid_ = true;
        irregular_steps_[irregular_head_] = poll_step_;
        irregular_head_ = (irregular_head_ + 1) % irregular_steps_.size();
        ++irregular_seen_;
        const std::uint64_t oldest = irregular_steps_[irregular_head_];
        if (irregular_seen_ >= kTimeFaultIrregularCount &&
            poll_step_ - oldest <= kTimeFaultWindowSteps) {
          if (!time_evidence_ || poll_step_ - time_evidence_step_ > kTimeFaultHoldSteps) {
            ++link_.time_faults;
            report_link_fault(LinkFaultKind::kIrregularSyncs, kSyncCanId, kTimeFaultIrregularCount);
          }
          time_evidence_ = true;
          time_evidence_step_ = poll_step_;
        }
      }
    }
    sync_seen_ = true;
    last_sync_ns_ = t_ns;
    sync_candidates_ = 0;
    other_line_interleaved_ = other_line_valid_;
    return true;
  }
  // Refused: a second time line, or a candidate for a new time base.
  ++link_.sync_rejected;
  if (second_line(t_ns)) {
    sync_candidates_ = 0;
    return false;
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
    --link_.sync_rejected;  // this one re-anchors instead
    ++link_.sync_reanchors;
    last_sync_ns_ = t_ns;
    sync_candidates_ = 0;
    left_line_valid_ = false;
    other_line_valid_ = false;
    time_base_restart_ = true;  // the next step forgets everything stamped in the old time base
    return true;
  }
  return false;
}

bool CanAdapter::second_line(TimeNs t_ns) {
  const TimeNs period_ns = ms_to_ns(cfg_.loop.period_ms);
  const auto plausible_after = [&](TimeNs from_ns) {
    const TimeNs d = t_ns - from_ns;
    return d >= period_ns / 2 && d <= kMaxSyncGapPeriods * period_ns + period_ns / 2;
  };
  // Behind the accepted line and one step after the line an irregular Sync left, or one step
  // after the previous refused Sync with an accepted one between them.
  const bool behind = t_ns < last_sync_ns_ + period_ns / 2 &&
                      t_ns >= last_sync_ns_ - kMaxSyncGapPeriods * period_ns - period_ns / 2;
  const bool conflict =
      (behind && left_line_valid_ && plausible_after(left_line_ns_)) ||
      (other_line_valid_ && other_line_interleaved_ && plausible_after(other_line_ns_));
  other_line_ns_ = t_ns;
  other_line_valid_ = true;
  other_line_interleaved_ = false;
  if (!conflict) {
    return false;
  }
  ++link_.sync_conflicts;
  if (!time_evidence_ || poll_step_ - time_evidence_step_ > kTimeFaultHoldSteps) {
    time_lines_reported_ = false;
  }
  time_evidence_ = true;
  time_evidence_step_ = poll_step_;
  if (!time_lines_reported_) {
    time_lines_reported_ = true;
    ++link_.time_faults;
    report_link_fault(LinkFaultKind::kTimeLines, kSyncCanId, link_.sync_conflicts);
  }
  return true;
}

void CanAdapter::report_link_fault(LinkFaultKind kind, std::uint32_t can_id, std::uint64_t count) {
  if (inputs_.link_fault_count < inputs_.link_faults.size()) {
    inputs_.link_faults[inputs_.link_fault_count++] = LinkFault{kind, can_id, count};
  }
}

void CanAdapter::note_counter_break(std::size_t spec_index, std::uint32_t can_id) {
  ++link_.counter_breaks;
  if (spec_index >= id_breaks_.size()) {
    return;
  }
  IdBreaks& b = id_breaks_[spec_index];
  const bool in_row = b.streak > 0 && poll_step_ - b.last_step <= kDuplicateSenderWindowSteps;
  if (!in_row) {
    b.streak = 0;
    b.flagged = false;
  }
  b.streak = std::min<std::uint32_t>(b.streak + 1, 0xFFFFFFFFU - 1);
  b.last_step = poll_step_;
  if (b.streak >= kDuplicateSenderBreaks && !b.flagged) {
    b.flagged = true;
    ++link_.duplicate_senders;
    report_link_fault(LinkFaultKind::kDuplicateSender, can_id, b.streak);
  }
}

void CanAdapter::note_own_id_frame(std::uint32_t can_id) {
  ++link_.own_id_frames;
  const bool in_row =
      own_id_streak_ > 0 && poll_step_ - own_id_last_step_ <= kForeignFirmwareWindowSteps;
  own_id_streak_ = in_row ? std::min<std::uint32_t>(own_id_streak_ + 1, 0xFFFFFFFFU - 1) : 1;
  own_id_last_step_ = poll_step_;
  if (own_id_streak_ < kForeignFirmwareFrames) {
    return;
  }
  if (!foreign_evidence_ || poll_step_ - foreign_evidence_step_ > kTimeFaultHoldSteps) {
    ++link_.foreign_firmware;
    report_link_fault(LinkFaultKind::kForeignFirmware, can_id, own_id_streak_);
  }
  foreign_evidence_ = true;
  foreign_evidence_step_ = poll_step_;
}

std::optional<SensorId> CanAdapter::sensor_stamp(const Queued& q) const {
  if (q.stamp_sensor &&
      cfg_.time.stamp[static_cast<std::size_t>(*q.stamp_sensor)].source == StampSource::kSensor) {
    return q.stamp_sensor;
  }
  return std::nullopt;
}

bool CanAdapter::judge_sample_counter(const proto::CanFrame& frame, const Queued& q,
                                      bool check_order) {
  const std::optional<SensorId> sensor = sensor_stamp(q);
  if (!sensor || poll_step_ == 0 || time_base_restart_) {
    return false;
  }
  const TimeNs period_ns = ms_to_ns(cfg_.loop.period_ms);
  const TimeNs earliest_ns = last_step_ns_ + period_ns / 2;
  // The latest step time is the unwrap's reference: a sample unwrapped against an earlier step
  // time can only come out 2^14 ms older, which those rules refuse too.
  const TimeNs latest_ns = last_step_ns_ + kMaxSyncGapPeriods * period_ns;
  const TimeNs t_ns = unwrap_sample_time(q.sample_time_ms, latest_ns);
  const bool motion = std::holds_alternative<AhrsMotionSample>(q.sample);
  return core_.front_end().refused_by_time_rules(*sensor, motion, t_ns, earliest_ns, check_order) &&
         receiver_.retract(frame);
}

std::optional<CanAdapter::Queued> CanAdapter::stray_withdrawal(const Queued& q) const {
  const std::optional<SensorId> sensor = sensor_stamp(q);
  const bool motion = std::holds_alternative<AhrsMotionSample>(q.sample);
  // The AHRS's Ahrs stream shares its state with the motion stream: not withdrawn.
  const bool eligible =
      (frame_bypassed_ || frame_contested_) && sensor && (motion || *sensor != SensorId::kAhrs);
  if (!eligible || !sensor) {
    return std::nullopt;
  }
  const SampleTrack& last = sample_track_[track_index(q)];
  if (!last.queued) {
    return std::nullopt;
  }
  Queued w;
  w.sample = StrayWithdrawal{*sensor, 0, frame_contested_, motion};
  w.stamp_sensor = sensor;
  w.sample_time_ms = last.sample_time_ms;
  w.rx_time_ns = kStepTimeNs;
  return w;
}

void CanAdapter::track_sample(const Queued& q, bool retracted, bool queued) {
  if (q.stamp_sensor && !retracted) {
    sample_track_[track_index(q)] = SampleTrack{queued, q.sample_time_ms};
  }
}

std::size_t CanAdapter::track_index(const Queued& q) {
  return std::holds_alternative<AhrsMotionSample>(q.sample)
             ? kSensorCount
             : static_cast<std::size_t>(q.stamp_sensor.value_or(SensorId::kAhrs));
}

bool CanAdapter::to_input(const proto::AnyMessage& msg, Queued& out) {
  const auto sensor_stamped = [&](SensorId sensor, std::uint16_t sample_time_ms) {
    out.stamp_sensor = sensor;
    out.sample_time_ms = sample_time_ms;
  };
  if (const auto* m = std::get_if<proto::Ahrs>(&msg)) {
    out.sample = AhrsSample{0, m->heading_rad, m->yaw_rate_rad_s, m->valid};
    sensor_stamped(SensorId::kAhrs, m->sample_time_ms);
  } else if (const auto* am = std::get_if<proto::AhrsMotion>(&msg)) {
    // A value at the signal's range limit was clipped by its sender: not a measurement.
    constexpr const auto& kAccelSpec =
        proto::tables::kAhrsMotion[proto::tables::AhrsMotionSignal::kAccelX];  // x, y, z alike
    constexpr double kClipM_s2 = kAccelSpec.max - 0.5 * kAccelSpec.factor;
    bool clipped = false;
    for (const double a : am->accel_m_s2) {
      clipped = clipped || std::abs(a) >= kClipM_s2;
    }
    out.sample = AhrsMotionSample{0, am->accel_m_s2[0], am->accel_m_s2[1], am->accel_m_s2[2],
                                  am->valid && !clipped};
    sensor_stamped(SensorId::kAhrs, am->sample_time_ms);
  } else if (const auto* tt = std::get_if<proto::ThrusterTelemetry>(&msg)) {
    out.sample = ThrusterTelemetrySample{tt->thruster, tt->thrust_n, tt->armed, 0};
  } else if (const auto* d = std::get_if<proto::PressureDepth>(&msg)) {
    out.sample = DepthSample{0, d->depth_m, d->valid};
    sensor_stamped(SensorId::kDepth, d->sample_time_ms);
  } else if (const auto* v = std::get_if<proto::DvlVelocity>(&msg)) {
    // A component at the signal's range limit (-4.096 or +4.094 m/s) was clipped by its sender.
    constexpr const auto& kSpec =
        proto::tables::kDvlVelocity[proto::tables::DvlVelocitySignal::kU];  // u, v, w alike
    constexpr double kLowM_s = kSpec.min + 0.5 * kSpec.factor;
    constexpr double kHighM_s = kSpec.max - 0.5 * kSpec.factor;
    bool clipped = false;
    for (const double c : {v->u_m_s, v->v_m_s, v->w_m_s}) {
      clipped = clipped || c <= kLowM_s || c >= kHighM_s;
    }
    out.sample = DvlSample{0, v->u_m_s, v->v_m_s, v->w_m_s, v->bottom_lock, clipped};
    sensor_stamped(SensorId::kDvl, v->sample_time_ms);
  } else if (const auto* p = std::get_if<proto::PositionFix>(&msg)) {
    out.sample = PositionFix{0, p->x_m, p->y_m, p->valid};
    sensor_stamped(SensorId::kPosition, p->sample_time_ms);
  } else if (const auto* h = std::get_if<proto::Heartbeat>(&msg)) {
    if (h->node_id == static_cast<std::uint8_t>(proto::NodeId::kSimulator)) {
      out.sample = HeartbeatSeen{PeerNode::kSimulator};
    } else if (h->node_id == static_cast<std::uint8_t>(proto::NodeId::kTopside)) {
      out.sample = HeartbeatSeen{PeerNode::kTopside};
    } else {
      return false;  // another node's heartbeat: nothing the core watches
    }
  } else {
    return false;
  }
  return true;
}

CoreSample CanAdapter::stamped(const Queued& q, TimeNs now_ns) {
  // Sample time on the firmware's clock, per the sensor's [time] stamp source (time_base.hpp).
  // Reception time on the step's clock: lock-step over SocketCAN the step's time; the
  // one-process bus's stamps are bus time; real time both are CLOCK_MONOTONIC.
  const TimeNs rx_ns = q.rx_time_ns == kStepTimeNs ? now_ns : q.rx_time_ns;
  CoreSample s = q.sample;
  std::visit(
      [&](auto& v) {
        if constexpr (std::is_same_v<std::decay_t<decltype(v)>, StrayWithdrawal>) {
          // The stray's stamp on this step's time base, as its sample got it (no age statistics).
          v.time_ns = resolve_sample_time(cfg_.time.stamp[static_cast<std::size_t>(v.sensor)],
                                          q.sample_time_ms, rx_ns, now_ns);
        } else if constexpr (requires { v.time_ns; }) {
          if (q.stamp_sensor) {  // to_input() names the sensor of every sample with a time
            v.time_ns = time_base_.sample_time(*q.stamp_sensor, q.sample_time_ms, rx_ns, now_ns);
          }
        } else if constexpr (requires { v.rx_ns; }) {
          v.rx_ns = rx_ns;
        }
      },
      s);
  return s;
}

// link_rejects() copies the receiver's reasons in order: RejectCount starts with them.
static_assert(static_cast<std::size_t>(RejectCount::kReservedBits) + 1U ==
                  static_cast<std::size_t>(proto::RejectReason::kReservedBits) &&
              static_cast<std::size_t>(RejectCount::kSync) + 1U == proto::kRejectReasonCount);

std::array<std::uint64_t, kRejectCountKinds> CanAdapter::link_rejects() const {
  std::array<std::uint64_t, kRejectCountKinds> t{};
  for (std::size_t i = 1; i < proto::kRejectReasonCount; ++i) {
    t[i - 1] = receiver_.rejected(static_cast<proto::RejectReason>(i));
  }
  t[static_cast<std::size_t>(RejectCount::kSync)] = link_.sync_rejected;
  t[static_cast<std::size_t>(RejectCount::kQueueOverflow)] = link_.queue_overflows;
  return t;
}

void CanAdapter::step(TimeNs now_ns, std::uint32_t step_index) {
  step_index_ = step_index;
  last_step_ns_ = now_ns;
  // Decode: the queued frames as CoreInputs, stamped on the (possibly new) time base. The link
  // faults poll() reported are already in inputs_ (cleared after the core's step).
  if (time_base_restart_) {
    time_base_restart_ = false;
    time_base_ = TimeBase(cfg_.time, cfg_.sensors.timeout_ms);
    heartbeat_sent_ = false;
    inputs_.time_base_restart = true;
  }
  for (std::size_t i = 0; i < queued_; ++i) {
    (void)inputs_.push_sample(stamped(queue_[i], now_ns));  // same capacity as queue_
  }
  for (std::size_t i = 0; i < commands_.size(); ++i) {
    (void)inputs_.push_command(commands_[i]);  // same capacity as commands_
  }
  queued_ = 0;
  commands_.clear();
  inputs_.link_rejects = link_rejects();
  inputs_.time_hold = sync_hold_;
  sync_hold_ = false;
  inputs_.time_fault = time_evidence_ && poll_step_ - time_evidence_step_ <= kTimeFaultHoldSteps;
  inputs_.bus_conflict =
      foreign_evidence_ && poll_step_ - foreign_evidence_step_ <= kTimeFaultHoldSteps;

  const CoreOutputs& out = core_.step(inputs_, now_ns);
  inputs_.clear();
  ++poll_step_;

  // Encode: the replies (answers to this step's commands), the setpoints (the latency-critical
  // frames), then the telemetry.
  for (std::size_t i = 0; i < out.reply_count; ++i) {
    send_message(out.replies[i]);
  }
  send_setpoints(out.thrust_n, out.armed);
  send_telemetry(now_ns, out);
}

void CanAdapter::shutdown(StopReason reason) {
  const CoreOutputs& out = core_.shutdown(reason);
  send_setpoints(out.thrust_n, false);
  proto::Heartbeat hb;
  hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kFirmware);
  hb.state = proto::NodeState::kStopping;
  hb.uptime_s = static_cast<std::uint32_t>(out.uptime_ns / kNsPerS);
  send_message(hb);
}

void CanAdapter::send(const proto::Encoded& e) {
  if (e.status == proto::EncodeStatus::kNotFinite ||
      e.status == proto::EncodeStatus::kBadInstance) {
    ++link_.tx_failures;
    return;
  }
  if (e.status == proto::EncodeStatus::kClamped) {
    ++link_.encode_clamped;
  }
  if (bus_.send(e.frame) != hal::SendResult::kSent) {
    ++link_.tx_failures;
  }
}

template <typename M>
void CanAdapter::send_message(const M& msg) {
  send(tx_.encode(msg));
}

void CanAdapter::send_setpoints(const ThrustVec& thrust_n, bool armed) {
  for (std::uint8_t group = 0; group < kSetpointFrames; ++group) {
    proto::ThrusterSetpoints sp;
    sp.group = group;
    sp.armed = armed;
    for (std::size_t i = 0; i < proto::kThrustersPerSetpointFrame; ++i) {
      const auto t =
          static_cast<Eigen::Index>(std::size_t{group} * proto::kThrustersPerSetpointFrame + i);
      sp.thrust_n[i] = t < thrust_n.size() ? thrust_n(t) : 0.0;
    }
    send_message(sp);
  }
}

void CanAdapter::send_failsafe_status(TimeNs now_ns, const CoreOutputs& out) {
  cause_ages_.update(out.active_causes, now_ns);
  proto::FailsafeStatus status;
  status.active_causes = out.active_causes;
  status.latched_causes = out.failsafe_causes;
  status.age_cause = cause_ages_.next();
  constexpr std::size_t kAge = proto::signal_index(proto::tables::kFailsafeStatus, "age");
  static_assert(kAge < proto::tables::kFailsafeStatus.size());
  constexpr double kAgeMax_s = proto::tables::kFailsafeStatus[kAge].max;
  status.age_s = std::min(
      static_cast<double>(cause_ages_.age_ns(status.age_cause, now_ns)) / kNsPerS, kAgeMax_s);
  send_message(status);
}

void CanAdapter::announce() {
  proto::Heartbeat hb;
  hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kFirmware);
  hb.state = proto::NodeState::kBooting;
  send_message(hb);
}

void CanAdapter::send_heartbeat(const CoreOutputs& out) {
  proto::Heartbeat hb;
  hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kFirmware);
  hb.state =
      out.mode == Mode::kFailsafe ? proto::NodeState::kDegraded : proto::NodeState::kOperational;
  hb.uptime_s = static_cast<std::uint32_t>(out.uptime_ns / kNsPerS);
  hb.health = out.mode == Mode::kFailsafe ? proto::Health::kError
              : out.healthy               ? proto::Health::kOk
                                          : proto::Health::kWarning;
  const hal::BusStats bs = bus_.stats();
  hb.rx_error_count = static_cast<std::uint8_t>(
      std::min<std::uint64_t>(bs.rx_errors + bs.rx_drops + receiver_.rejected_total(), 255U));
  hb.tx_error_count = static_cast<std::uint8_t>(
      std::min<std::uint64_t>(bs.tx_errors + bs.tx_no_space + link_.tx_failures, 255U));
  send_message(hb);
}

void CanAdapter::send_loop_timing() {
  // The scheduler's statistics as last handed over by set_timing() (jitter is 0 in
  // lock-step, which has no deadlines).
  proto::LoopTiming timing;
  timing.jitter_mean_us = ns_to_us_saturated(timing_.jitter_mean_ns);
  timing.compute_mean_us = ns_to_us_saturated(timing_.compute_mean_ns);
  timing.jitter_max_us = ns_to_us_saturated(static_cast<double>(timing_.jitter_max_ns));
  timing.compute_max_us = ns_to_us_saturated(static_cast<double>(timing_.compute_max_ns));
  send_message(timing);
}

void CanAdapter::send_thruster_lag() {
  // The thruster lag in use per group (docs/firmware.md, "Thruster lag model").
  const ThrusterModel& tm = core_.thruster_model();
  const auto source = [](const LagEstimate& e) {
    return !e.identified ? std::uint8_t{0}
                         : (e.from_acceleration ? std::uint8_t{2} : std::uint8_t{1});
  };
  const LagEstimate& heave = tm.estimate(LagGroup::kHeave);
  const LagEstimate& horizontal = tm.estimate(LagGroup::kHorizontal);
  const ThrusterModelCounters& tc = tm.counters();
  proto::ThrusterLag lag;
  lag.heave_tau_ms = heave.tau_s * 1e3;
  lag.horizontal_tau_ms = horizontal.tau_s * 1e3;
  lag.heave_source = source(heave);
  lag.horizontal_source = source(horizontal);
  lag.heave_confidence = heave.confidence;
  lag.horizontal_confidence = horizontal.confidence;
  lag.telemetry_refused = static_cast<std::uint8_t>(std::min<std::uint64_t>(
      tc.telemetry_rejected + tc.telemetry_implausible + tc.telemetry_inconsistent +
          tc.telemetry_late + tc.telemetry_ignored,
      255U));
  send_message(lag);
}

void CanAdapter::send_telemetry(TimeNs now_ns, const CoreOutputs& out) {
  // First after the setpoints: the TimeSync's time is now_ns, so send it as close to it as we can.
  proto::TimeSync time_sync;
  if (time_base_.time_sync_due(now_ns, time_sync)) {
    const std::uint64_t failures_before = link_.tx_failures;
    send_message(time_sync);
    time_base_.time_sync_sent(link_.tx_failures == failures_before);
  }

  proto::ControllerSigma sigma;
  proto::ControllerError error;
  for (std::size_t i = 0; i < 4; ++i) {
    sigma.sigma[i] = out.sigma(static_cast<Eigen::Index>(i));
    // Past the signal's range the error is sent as the range marker (the signal's end), an
    // in-range error never reaches it: a clipped error is flagged, not silently wrong.
    error.error[i] = proto::with_range_marker(proto::tables::kControllerError[i],
                                              out.error(static_cast<Eigen::Index>(i)));
  }
  send_message(sigma);
  send_message(error);

  proto::ControllerFaults faults;
  faults.failsafe_reason = wire_causes(out.failsafe_causes);
  faults.overrun_count = static_cast<std::uint16_t>(timing_.overruns & 0xFFFFU);
  faults.rx_reject_count = static_cast<std::uint16_t>(receiver_.rejected_total() & 0xFFFFU);
  faults.stale_sensor_count = static_cast<std::uint8_t>(out.sensor_failures & 0xFFU);
  faults.nonfinite_count = static_cast<std::uint8_t>(out.non_finite & 0x0FU);
  faults.saturated_mask = out.saturated_mask;
  send_message(faults);
  send_failsafe_status(now_ns, out);

  // Due after a period, and also when time ran backwards: the heartbeat never stops.
  if (!heartbeat_sent_ || now_ns < last_heartbeat_sent_ns_ ||
      now_ns - last_heartbeat_sent_ns_ >= ms_to_ns(cfg_.heartbeat.period_ms)) {
    heartbeat_sent_ = true;
    last_heartbeat_sent_ns_ = now_ns;
    send_heartbeat(out);
    send_loop_timing();
    send_thruster_lag();
  }

  // Last: the lock-step simulator takes ControllerStatus as "this step is complete".
  proto::ControllerStatus status;
  status.mode = wire_mode(out.mode, out.tracking);
  status.controller = static_cast<std::uint8_t>(out.controller);
  status.trajectory_id = 0;
  status.step_index = step_index_ & 0xFFFFFU;
  status.loop_time_us =
      saturate_u16(static_cast<std::uint64_t>(timing_.last_compute_ns / hal::kNsPerUs));
  send_message(status);
}

}  // namespace auv::firmware
