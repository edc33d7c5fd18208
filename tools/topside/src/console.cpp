#include "auv/topside/console.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <variant>

#include "auv/protocol/text_codec.hpp"

namespace auv::topside {

using namespace auv::proto;

namespace {

std::string value_name(MessageKind kind, std::string_view signal, std::int64_t raw) {
  for (const ValueName& n : value_names(kind, signal)) {
    if (n.raw == raw) {
      return std::string(n.name);
    }
  }
  return std::to_string(raw);
}

std::string json_number(double v) {
  if (!std::isfinite(v)) {
    return "null";
  }
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

std::string fmt(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* format, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, format);
  std::vsnprintf(buf, sizeof(buf), format, ap);
  va_end(ap);
  return buf;
}

bool in_mode(const Telemetry& t, std::initializer_list<VehicleMode> modes) {
  return t.status.msg && std::find(modes.begin(), modes.end(), t.status.msg->mode) != modes.end();
}

}  // namespace

std::string mode_name(VehicleMode m) {
  return value_name(MessageKind::kControllerStatus, "mode", static_cast<std::int64_t>(m));
}
std::string controller_name(ControllerId c) {
  return value_name(MessageKind::kControllerStatus, "controller", c);
}
std::string causes_text(std::uint8_t mask) {
  std::string out;
  for (const ValueName& n : bit_names(MessageKind::kFailsafeStatus, "active")) {
    if (n.raw < std::numeric_limits<std::uint8_t>::digits && (mask & (1U << n.raw)) != 0) {
      out += out.empty() ? "" : ",";
      out += n.name;
    }
  }
  return out.empty() ? "none" : out;
}

std::vector<ActiveCause> active_causes(const Telemetry& t, std::int64_t now_ns) {
  std::vector<ActiveCause> out;
  if (!t.failsafe.msg) {
    return out;
  }
  for (std::size_t i = 0; i < kFailsafeCauseCount; ++i) {
    const auto cause = static_cast<FailsafeCause>(i);
    if (cause == FailsafeCause::kNone || (t.failsafe.msg->active_causes & bit(cause)) == 0) {
      continue;
    }
    const Latest<double>& a = t.cause_age_s[i];
    out.push_back({std::string(to_string(cause)),
                   a.msg ? *a.msg + static_cast<double>(now_ns - a.time_ns) * 1e-9 : std::nan("")});
  }
  return out;
}

std::string active_causes_text(const std::vector<ActiveCause>& causes) {
  std::string out;
  for (const ActiveCause& a : causes) {
    out += (out.empty() ? "" : ", ") + a.name + " " +
           (std::isfinite(a.age_s) ? fmt("%.1f s", a.age_s) : std::string("?"));
  }
  return out.empty() ? "none" : out;
}
bool parse_controller(const std::string& text, ControllerId& out) {
  for (const ValueName& n : value_names(MessageKind::kCommand, "controller")) {
    if (text == n.name || text == std::to_string(n.raw)) {
      out = static_cast<ControllerId>(n.raw);
      return true;
    }
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Console
// ---------------------------------------------------------------------------------------------

Console::Console(ConsoleIo io, ConsoleOptions options)
    : io_(std::move(io)),
      opt_(options),
      rx_(LinkReceiverConfig{15, true, true}),
      start_ns_(io_.now_ns()) {}

bool Console::pump(int budget_ms) {
  maybe_heartbeat();
  io_.wait(budget_ms);
  RxFrame f;
  while (io_.bus->receive(f)) {
    handle(f.frame, now());
  }
  maybe_heartbeat();
  return !send_failed_;
}

bool Console::wait_for(std::int64_t deadline_ns, std::int64_t after_ns,
                       const std::function<bool(const Telemetry&)>& pred) {
  std::uint64_t seen = tel_.status.count;
  while (!stop_requested() && now() < deadline_ns) {
    const auto left_ms = static_cast<int>((deadline_ns - now()) / kNsPerMs);
    if (!pump(std::clamp(left_ms, 1, 50))) {
      return false;
    }
    if (tel_.status.count != seen) {
      seen = tel_.status.count;
      if (tel_.status.time_ns > after_ns && pred(tel_)) {
        return true;
      }
    }
  }
  return false;
}

bool Console::wait_first_status(std::int64_t deadline_ns, std::string& error) {
  if (tel_.status.msg || wait_for(deadline_ns, 0, [](const Telemetry&) { return true; })) {
    return true;
  }
  error = send_failed_
              ? send_error_
              : "no ControllerStatus (0x400) from auv-fw on " + io_.interface + " within " +
                    json_number(opt_.timeout_s) + " s: is the firmware running on this bus?";
  return false;
}

bool Console::wait_firmware_time(std::int64_t deadline_ns) {
  while (!fw_offset_known_ && !stop_requested() && now() < deadline_ns) {
    if (!pump(50)) {
      return false;
    }
  }
  return fw_offset_known_;
}

bool Console::foreign_topside(std::int64_t now_ns) const {
  return foreign_hb_seen_ && now_ns - foreign_hb_ns_ < kForeignHeartbeatHold_ns;
}

bool Console::sending_heartbeat() const {
  const std::int64_t t = now();
  return t - start_ns_ >= kHeartbeatListen_ns && !foreign_topside(t);
}

bool Console::listen_before_commands(Outcome& out) {
  // After kCommandListen_ns of silence on 0x020 the firmware takes our first counter as a new
  // session; a Command heard meanwhile set the counter that continues it.
  while (now() - start_ns_ < kCommandListen_ns) {
    if (stop_requested()) {
      return false;
    }
    const auto left_ms = static_cast<int>((start_ns_ + kCommandListen_ns - now()) / kNsPerMs);
    if (!pump(std::clamp(left_ms, 1, 50))) {
      out.error = send_error_;
      return false;
    }
  }
  return true;
}

bool Console::settled_by_reply(const Command& cmd, std::int64_t sent_ns,
                               std::uint64_t& replies_seen, std::int64_t deadline_ns,
                               Outcome& out) {
  const std::size_t n_new = static_cast<std::size_t>(tel_.reply.count - replies_seen);
  replies_seen = tel_.reply.count;
  for (std::size_t i = reply_log_.size() - std::min(n_new, reply_log_.size());
       i < reply_log_.size(); ++i) {
    const auto& [r, t_ns] = reply_log_[i];
    if (r.command != cmd.command || t_ns <= sent_ns) {
      continue;
    }
    out.reply = r;
    if (r.outcome == CommandOutcome::kAccepted || r.outcome == CommandOutcome::kChallenge) {
      out.ok = true;
      return true;
    }
    if (out.resent && cmd.command == CommandCode::kArmConfirm &&
        r.outcome == CommandOutcome::kNoChallenge) {
      // The first confirm was applied if the vehicle is armed now (its reply was lost).
      const std::int64_t reply_ns = t_ns;
      out.ok = wait_for(deadline_ns, reply_ns, [](const Telemetry&) { return true; }) &&
               in_mode(tel_, {VehicleMode::kArmedHold, VehicleMode::kTracking});
      out.applied_before_resend = out.ok;
    }
    return true;
  }
  return false;
}

Console::Outcome Console::command(const Command& cmd, std::int64_t deadline_ns) {
  Outcome out;
  if (!listen_before_commands(out) || !send(cmd, out.error)) {
    return out;
  }
  std::int64_t sent_ns = now();
  std::uint64_t seen = tel_.status.count;
  std::uint64_t replies_seen = tel_.reply.count;
  const bool have_rejects = tel_.faults.msg.has_value();
  const std::uint16_t rejects_before = have_rejects ? tel_.faults.msg->rx_reject_count : 0;
  int statuses = 0;
  while (!stop_requested() && now() < deadline_ns) {
    const auto left_ms = static_cast<int>((deadline_ns - now()) / kNsPerMs);
    if (!pump(std::clamp(left_ms, 1, 50))) {
      out.error = send_error_;
      return out;
    }
    if (settled_by_reply(cmd, sent_ns, replies_seen, deadline_ns, out)) {
      return out;
    }
    if (tel_.status.count == seen) {
      continue;
    }
    seen = tel_.status.count;
    if (tel_.status.time_ns <= sent_ns) {
      continue;
    }
    // The firmware sends ControllerFaults just before ControllerStatus: a rise in its
    // rx_reject_count without a reply is the link check refusing a frame (perhaps ours).
    const bool link_refused = have_rejects && tel_.faults.msg && tel_.faults.time_ns > sent_ns &&
                              tel_.faults.msg->rx_reject_count != rejects_before;
    if (!out.resent && (link_refused || ++statuses >= kResendAfterStatusFrames)) {
      if (!send(cmd, out.error)) {
        return out;
      }
      out.resent = true;
      sent_ns = now();
    }
  }
  return out;
}

bool Console::send(const Command& plain, std::string& error) {
  Command cmd = plain;
  if (opt_.key) {
    auto fv = static_cast<std::uint32_t>((now() + fw_offset_ns_) / kNsPerMs);
    if (freshness_used_ && static_cast<std::int32_t>(fv - last_freshness_) <= 0) {
      fv = last_freshness_ + 1U;
    }
    freshness_used_ = true;
    last_freshness_ = fv;
    const std::uint32_t nonce = cmd.command == CommandCode::kArmConfirm ? cmd.auth : 0U;
    cmd.freshness = static_cast<std::uint16_t>(fv % auth::kFreshnessModulo);
    cmd.auth = auth::command_mac(*opt_.key, data_id(*find_spec(MessageKind::kCommand, 0)),
                                 static_cast<std::uint8_t>(cmd.command), cmd.controller,
                                 cmd.trajectory_id, fv, nonce);
  }
  const Encoded e = tx_.encode(cmd);
  if (e.status != EncodeStatus::kOk) {
    error = "the codec refused the command (encode status " +
            std::to_string(static_cast<int>(e.status)) + ")";
    return false;
  }
  if (!send_frame(e.frame)) {
    error = send_error_;
    return false;
  }
  ++commands_sent_;
  return true;
}

void Console::maybe_heartbeat() {
  const std::int64_t t = now();
  if (t - start_ns_ < kHeartbeatListen_ns || foreign_topside(t) ||
      (heartbeats_sent_ != 0 && t - last_hb_ns_ < kHeartbeatPeriod_ns)) {
    return;
  }
  Heartbeat hb;
  hb.node_id = static_cast<std::uint8_t>(NodeId::kTopside);
  hb.state = NodeState::kOperational;
  hb.uptime_s = static_cast<std::uint32_t>((t - start_ns_) / kNsPerS);
  hb.health = Health::kOk;
  const BusStats st = io_.bus->stats();
  hb.rx_error_count = static_cast<std::uint8_t>(
      std::min<std::uint64_t>(st.rx_errors + st.rx_drops + rx_.rejected_total(), 255U));
  hb.tx_error_count =
      static_cast<std::uint8_t>(std::min<std::uint64_t>(st.tx_errors + st.tx_no_space, 255U));
  last_hb_ns_ = t;
  const Encoded e = tx_.encode(hb);
  if (e.status == EncodeStatus::kOk && send_frame(e.frame)) {
    ++heartbeats_sent_;
  }
}

bool Console::send_frame(const CanFrame& frame) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    const SendResult r = io_.bus->send(frame);
    if (r == SendResult::kSent) {
      return true;
    }
    if (r == SendResult::kError) {
      break;
    }
    io_.wait(5);
  }
  send_failed_ = true;
  const int err = io_.bus->stats().last_errno;
  send_error_ = "cannot send on " + io_.interface + " (errno " + std::to_string(err) + ": " +
                std::strerror(err) + "); is the interface up?";
  return false;
}

void Console::follow_counters(const AnyDecoded& d, std::int64_t t) {
  // Another console's frames set the counters this one continues with (also when this console's
  // own receiver refuses them for their counter: two consoles interleaving).
  if (d.spec != nullptr && (d.ok() || d.reason == RejectReason::kRepeatedCounter ||
                            d.reason == RejectReason::kSkippedCounter)) {
    const bool topside_hb = d.spec->kind == MessageKind::kHeartbeat &&
                            d.spec->instance == static_cast<std::uint8_t>(NodeId::kTopside);
    if (d.spec->kind == MessageKind::kCommand || topside_hb) {
      tx_.set_next(d.spec->id, static_cast<std::uint8_t>(d.counter + 1U));
    }
    if (topside_hb) {
      foreign_hb_seen_ = true;
      foreign_hb_ns_ = t;
    }
  }
}

void Console::on_heartbeat(const Heartbeat& hb, std::int64_t t) {
  if (hb.node_id >= tel_.heartbeats.size()) {
    return;
  }
  auto& latest = tel_.heartbeats[hb.node_id];
  if (hb.node_id == static_cast<std::uint8_t>(NodeId::kFirmware)) {
    if (latest.msg && hb.uptime_s < latest.msg->uptime_s) {
      restarts_.push_back(FirmwareRestart{t, latest.msg->uptime_s, hb.uptime_s, fw_controller_});
    }
    fw_controller_.reset();
    if (tel_.status.msg) {
      fw_controller_ = tel_.status.msg->controller;
    }
  }
  latest.set(hb, t);
}

void Console::on_failsafe_status(const FailsafeStatus& fs, std::int64_t t) {
  tel_.failsafe.set(fs, t);
  for (std::size_t i = 0; i < tel_.cause_age_s.size(); ++i) {
    if ((fs.active_causes & bit(static_cast<FailsafeCause>(i))) == 0) {
      tel_.cause_age_s[i] = {};
    }
  }
  if (fs.age_cause != FailsafeCause::kNone) {
    tel_.cause_age_s[static_cast<std::size_t>(fs.age_cause)].set(fs.age_s, t);
  }
}

void Console::on_time_sync(const TimeSync& ts, std::int64_t t) {
  // Two-step: this frame carries the firmware time of the previous one, received at ts_rx_ns_ on
  // this console's clock.
  if (ts.previous_valid && ts_seen_ &&
      ts.sequence == (ts_sequence_ + 1U) % kTimeSyncSequenceModulo) {
    fw_offset_ns_ = static_cast<std::int64_t>(ts.previous_time_us) * 1000 - ts_rx_ns_;
    fw_offset_known_ = true;
  }
  ts_seen_ = true;
  ts_sequence_ = ts.sequence;
  ts_rx_ns_ = t;
}

void Console::handle(const CanFrame& frame, std::int64_t t) {
  const AnyDecoded d = rx_.accept(frame, t);
  follow_counters(d, t);
  if (!d.ok()) {
    return;
  }
  const AnyMessage& m = d.msg;
  if (const auto* s = std::get_if<ControllerStatus>(&m)) {
    tel_.status.set(*s, t);
  } else if (const auto* sg = std::get_if<ControllerSigma>(&m)) {
    tel_.sigma.set(*sg, t);
  } else if (const auto* er = std::get_if<ControllerError>(&m)) {
    tel_.error.set(*er, t);
  } else if (const auto* fa = std::get_if<ControllerFaults>(&m)) {
    tel_.faults.set(*fa, t);
  } else if (const auto* lt = std::get_if<LoopTiming>(&m)) {
    tel_.timing.set(*lt, t);
  } else if (const auto* sp = std::get_if<ThrusterSetpoints>(&m)) {
    if (sp->group < tel_.setpoints.size()) {
      tel_.setpoints[sp->group].set(*sp, t);
    }
  } else if (const auto* tt = std::get_if<ThrusterTelemetry>(&m)) {
    if (d.spec->instance < tel_.thrusters.size()) {
      tel_.thrusters[d.spec->instance].set(*tt, t);
    }
  } else if (const auto* hb = std::get_if<Heartbeat>(&m)) {
    on_heartbeat(*hb, t);
  } else if (const auto* a = std::get_if<Ahrs>(&m)) {
    tel_.ahrs.set(*a, t);
  } else if (const auto* am = std::get_if<AhrsMotion>(&m)) {
    tel_.ahrs_motion.set(*am, t);
  } else if (const auto* p = std::get_if<PressureDepth>(&m)) {
    tel_.depth.set(*p, t);
  } else if (const auto* v = std::get_if<DvlVelocity>(&m)) {
    tel_.dvl.set(*v, t);
  } else if (const auto* pf = std::get_if<PositionFix>(&m)) {
    tel_.position.set(*pf, t);
  } else if (const auto* fs = std::get_if<FailsafeStatus>(&m)) {
    on_failsafe_status(*fs, t);
  } else if (const auto* cr = std::get_if<CommandReply>(&m)) {
    tel_.reply.set(*cr, t);
    reply_log_.emplace_back(*cr, t);
    if (reply_log_.size() > 64) {
      reply_log_.erase(reply_log_.begin(), reply_log_.begin() + 32);
    }
  } else if (const auto* ts = std::get_if<TimeSync>(&m)) {
    on_time_sync(*ts, t);
  }
}

// ---------------------------------------------------------------------------------------------
// Operator commands
// ---------------------------------------------------------------------------------------------

namespace {

/// The arming sequence (docs/protocol.md, "Command authority"): first a topside heartbeat on the
/// bus (this console's, after its listen, or another console's) for two firmware steps (with
/// heartbeat.require_topside the arm preconditions include it); then the arm request, the
/// firmware's CommandReply challenge, and the arm confirm carrying the challenge's nonce.
Console::Outcome arm_sequence(Console& c, std::int64_t timeout_ns) {
  const std::int64_t hb_deadline = c.start_ns() + kHeartbeatListen_ns + timeout_ns;
  (void)c.wait_for(hb_deadline, 0, [&c](const Telemetry&) {
    return c.heartbeats_sent() > 0 || c.foreign_heartbeat();
  });
  int steps = 0;
  (void)c.wait_for(hb_deadline, c.now(), [&](const Telemetry&) { return ++steps >= 2; });
  const std::int64_t deadline_ns = c.now() + timeout_ns;
  Command request;
  request.command = CommandCode::kArm;
  Console::Outcome challenge = c.command(request, deadline_ns);
  if (!challenge.ok || !challenge.reply || challenge.reply->outcome != CommandOutcome::kChallenge) {
    challenge.ok = false;
    return challenge;
  }
  Command confirm;
  confirm.command = CommandCode::kArmConfirm;
  confirm.auth = challenge.reply->nonce;
  Console::Outcome armed = c.command(confirm, deadline_ns);
  armed.resent = armed.resent || challenge.resent;
  return armed;
}

std::string refusal_hint(const std::string& name, const Telemetry& t) {
  if (t.status.msg && t.status.msg->mode == VehicleMode::kFailsafe) {
    return "the vehicle is in failsafe (causes: " +
           (t.failsafe.msg ? causes_text(t.failsafe.msg->latched_causes)
            : t.faults.msg ? causes_text(t.faults.msg->failsafe_reason)
                           : std::string("?")) +
           "); disarm first, then clear the cause";
  }
  if (name == "select") {
    return "a controller is selected only while disarmed";
  }
  if (name == "start" || name == "hold") {
    return name + " is accepted only while armed (arm first)";
  }
  return "";
}

}  // namespace

CommandRun run_command(Console& c, const CommandRequest& req, std::int64_t deadline_ns) {
  const std::int64_t t0 = c.now();
  const auto timeout_ns = static_cast<std::int64_t>(c.options().timeout_s * 1e9);
  CommandRun run;
  Command cmd;
  switch (req.name) {
    case CommandName::kArm:
      run.name = "arm";
      run.expected = "mode armed_hold";
      run.outcome = arm_sequence(c, timeout_ns);
      break;
    case CommandName::kDisarm:
      run.name = "disarm";
      run.expected = "mode disarmed";
      cmd.command = CommandCode::kDisarm;
      break;
    case CommandName::kSelect:
      run.name = "select";
      run.expected = "mode disarmed, controller " + controller_name(req.controller);
      cmd.command = CommandCode::kSelectController;
      cmd.controller = req.controller;
      break;
    case CommandName::kStart:
      run.name = "start";
      run.expected = "mode tracking";
      cmd.command = CommandCode::kStartTrajectory;
      cmd.trajectory_id = req.trajectory;
      break;
    case CommandName::kHold:
      run.name = "hold";
      run.expected = "mode armed_hold";
      cmd.command = CommandCode::kHold;
      break;
  }
  if (req.name != CommandName::kArm) {
    run.outcome =
        c.command(cmd, std::max(deadline_ns, c.start_ns() + kCommandListen_ns + timeout_ns));
  }
  // The ControllerStatus after the reply: the mode the command led to, for the report.
  if (run.outcome.ok) {
    const std::int64_t after = c.telemetry().reply.time_ns;
    (void)c.wait_for(c.now() + timeout_ns, after, [](const Telemetry&) { return true; });
  }
  run.elapsed_s = static_cast<double>(c.now() - t0) * 1e-9;
  return run;
}

std::string reply_reason(const CommandReply& r, std::optional<std::uint8_t> every_cause) {
  const std::string causes = causes_text(every_cause.value_or(r.causes));
  switch (r.outcome) {
    case CommandOutcome::kRefusedUnhealthy:
      return "a failsafe trigger is active (causes: " + causes +
             "): arming needs fresh sensors, a live simulator heartbeat and, with "
             "heartbeat.require_topside, the topside heartbeat";
    case CommandOutcome::kRefusedFailsafe:
      return "failsafe is latched (causes: " + causes + "); disarm first";
    case CommandOutcome::kRefusedWrongMode:
      return "not in this mode";
    case CommandOutcome::kNoChallenge:
      return "the arm confirm found no open challenge (another confirm or a disarm used or "
             "cancelled it)";
    case CommandOutcome::kWrongNonce:
      return "the arm confirm carried another nonce (or MAC) than the challenge; the challenge "
             "is cancelled";
    case CommandOutcome::kExpired:
      return "the arm confirm came after the challenge's validity";
    case CommandOutcome::kBadMac:
      return "the MAC did not verify: auv-fw runs in authenticated mode ([authority] mac_key) "
             "and this console has no key or another one (--key-file)";
    case CommandOutcome::kStaleFreshness:
      return "the freshness value was too old or not newer than the last accepted command";
    case CommandOutcome::kBadArgument:
      return "unknown controller or trajectory id";
    case CommandOutcome::kRefusedTooFar:
      return "the trajectory's first reference is farther from the vehicle's estimate than "
             "auv-fw's [failsafe] start_max_distance_m";
    case CommandOutcome::kAccepted:
    case CommandOutcome::kChallenge:
      break;
  }
  return "";
}

namespace {
/// The message of a command auv-fw refused: the outcome, its causes (FailsafeStatus's full mask
/// when known: latched for refused_failsafe, else active), a hint for a wrong mode, and the
/// ControllerStatus seen.
std::string refusal_message(const CommandRun& run, const CommandReply& reply, const Telemetry& t,
                            const std::string& seen) {
  std::string message = run.name + " refused by auv-fw: " + std::string(to_string(reply.outcome));
  std::optional<std::uint8_t> every_cause;
  if (t.failsafe.msg) {
    every_cause = reply.outcome == CommandOutcome::kRefusedFailsafe ? t.failsafe.msg->latched_causes
                                                                    : t.failsafe.msg->active_causes;
  }
  const std::string reason = reply_reason(reply, every_cause);
  if (!reason.empty()) {
    message += ", " + reason;
  }
  const std::string hint = refusal_hint(run.name, t);
  if (reply.outcome == CommandOutcome::kRefusedWrongMode && !hint.empty()) {
    message += " (" + hint + ")";
  }
  message += "; ControllerStatus shows " + seen;
  return message;
}

/// The --json report line of a command: its outcome, the mode and controller seen, a note and
/// the error message (null when accepted).
std::string command_json(const CommandRun& run, const Telemetry& t, const std::string& note,
                         const std::string& message) {
  const Console::Outcome& o = run.outcome;
  return "{\"command\":\"" + run.name + "\",\"ok\":" + (o.ok ? "true" : "false") +
         ",\"resent\":" + (o.resent ? "true" : "false") +
         ",\"outcome\":" + (o.reply ? json_string(to_string(o.reply->outcome)) : "null") +
         ",\"elapsed_s\":" + json_number(run.elapsed_s) +
         ",\"mode\":" + (t.status.msg ? json_string(mode_name(t.status.msg->mode)) : "null") +
         ",\"controller\":" +
         (t.status.msg ? json_string(controller_name(t.status.msg->controller)) : "null") +
         ",\"expected\":" + json_string(run.expected) +
         ",\"note\":" + (note.empty() ? "null" : json_string(note)) +
         ",\"error\":" + (o.ok ? "null" : json_string(message)) + "}\n";
}
}  // namespace

CommandReport report_command(const Console& c, const CommandRun& run, bool json) {
  const Telemetry& t = c.telemetry();
  std::string seen = "no ControllerStatus";
  if (t.status.msg) {
    seen = "mode " + mode_name(t.status.msg->mode) + ", controller " +
           controller_name(t.status.msg->controller);
  }
  CommandReport rep;
  const Console::Outcome& o = run.outcome;
  std::string message;
  if (!o.ok) {
    if (!o.error.empty()) {
      message = run.name + ": " + o.error;
    } else if (c.stop_requested()) {
      message =
          run.name + ": interrupted before the firmware's reply; ControllerStatus shows " + seen;
    } else if (o.reply) {
      message = refusal_message(run, *o.reply, t, seen);
    } else {
      message = run.name + " not answered: no CommandReply from auv-fw within " +
                json_number(c.options().timeout_s) + " s (sent " + (o.resent ? "twice" : "once") +
                "); ControllerStatus shows " + seen + ", expected " + run.expected;
    }
    rep.stderr_text = "auv-topside: " + message + "\n";
  }
  const std::string note =
      run.name == "select" && o.ok
          ? "kept until auv-fw restarts: it then starts with its configured controller"
          : "";
  if (json) {
    rep.stdout_text = command_json(run, t, note, message);
  } else if (o.ok) {
    rep.stdout_text = fmt(
        "%s: accepted by auv-fw, %s (%.2f s%s)%s\n", run.name.c_str(), seen.c_str(), run.elapsed_s,
        o.applied_before_resend ? ", applied by the first frame (its reply was lost)"
        : o.resent              ? ", sent twice"
                                : "",
        note.empty() ? "" : ("; " + note).c_str());
  }
  rep.exit_code = o.ok ? 0 : 1;
  return rep;
}

// ---------------------------------------------------------------------------------------------
// Status
// ---------------------------------------------------------------------------------------------

namespace {

double age_ms(std::int64_t now_ns, std::int64_t t_ns) {
  return static_cast<double>(now_ns - t_ns) / static_cast<double>(kNsPerMs);
}

std::string age_text(double ms) {
  return ms < 10'000.0 ? fmt("%.0f ms", ms) : fmt("%.0f s", ms * 1e-3);
}

std::string node_name(std::size_t node) {
  const MessageSpec* spec = find_spec(MessageKind::kHeartbeat, static_cast<std::uint8_t>(node));
  std::string n = spec != nullptr ? std::string(spec->name) : "node" + std::to_string(node);
  if (n.rfind("Heartbeat", 0) == 0) {
    n = n.substr(9);
  }
  for (char& ch : n) {
    ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  }
  return n;
}

double heartbeat_stale_ms(std::size_t node) {
  const MessageSpec* spec = find_spec(MessageKind::kHeartbeat, static_cast<std::uint8_t>(node));
  const double cycle = spec != nullptr && spec->cycle_time_ms > 0 ? spec->cycle_time_ms : 1000.0;
  return kStaleHeartbeatPeriods * cycle;
}

double sensor_stale_ms(MessageKind kind) {
  const MessageSpec* spec = find_spec(kind, 0);
  const double cycle = spec != nullptr ? spec->cycle_time_ms : 0.0;
  return std::max(kStaleSensorPeriods * cycle, kStaleSensorMin_ms);
}

/// A value at the wire's range limit of its signal: the true value may be beyond it.
bool at_limit(MessageKind kind, std::string_view signal, double v) {
  const MessageSpec* spec = find_spec(kind, 0);
  if (spec == nullptr) {
    return false;
  }
  for (const SignalSpec& s : spec->signals) {
    if (s.name == signal) {
      return v >= s.max - 0.5 * s.factor || v <= s.min + 0.5 * s.factor;
    }
  }
  return false;
}

std::vector<double> thrusts(const Telemetry& t) {
  std::vector<double> out(kThrusterCount, std::nan(""));
  for (std::size_t g = 0; g < t.setpoints.size(); ++g) {
    const auto& msg = t.setpoints[g].msg;
    if (!msg) {
      continue;
    }
    for (std::size_t i = 0; i < kThrustersPerSetpointFrame; ++i) {
      const std::size_t k = g * kThrustersPerSetpointFrame + i;
      if (k < out.size()) {
        out[k] = msg->thrust_n[i];
      }
    }
  }
  return out;
}

template <typename V>
std::string json_array(const V& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) {
    s += (i ? "," : "") + json_number(v[i]);
  }
  return s + "]";
}

struct SensorView {
  const char* name;
  bool seen;
  bool valid;
  std::int64_t time_ns;
  double stale_ms;
};
std::vector<SensorView> sensors(const Telemetry& t) {
  const auto view = [](const char* name, MessageKind kind, const auto& l, auto valid) {
    return SensorView{name, l.msg.has_value(), l.msg ? valid(*l.msg) : false, l.time_ns,
                      sensor_stale_ms(kind)};
  };
  return {view("ahrs", MessageKind::kAhrs, t.ahrs, [](const Ahrs& m) { return m.valid; }),
          view("ahrs_motion", MessageKind::kAhrsMotion, t.ahrs_motion,
               [](const AhrsMotion& m) { return m.valid; }),
          view("depth", MessageKind::kPressureDepth, t.depth,
               [](const PressureDepth& m) { return m.valid; }),
          view("dvl", MessageKind::kDvlVelocity, t.dvl,
               [](const DvlVelocity& m) { return m.bottom_lock; }),
          view("position", MessageKind::kPositionFix, t.position,
               [](const PositionFix& m) { return m.valid; })};
}

/// Names of the telemetry signals at their wire limit (clipped) in the latest frames.
std::vector<std::string> clipped(const Telemetry& t) {
  std::vector<std::string> out;
  static constexpr std::array<const char*, 4> kAxes{"x", "y", "z", "yaw"};
  for (std::size_t i = 0; i < 4; ++i) {
    if (t.error.msg && at_limit(MessageKind::kControllerError, std::string("error_") + kAxes[i],
                                t.error.msg->error[i])) {
      out.push_back(std::string("error_") + kAxes[i]);
    }
    if (t.sigma.msg && at_limit(MessageKind::kControllerSigma, std::string("sigma_") + kAxes[i],
                                t.sigma.msg->sigma[i])) {
      out.push_back(std::string("sigma_") + kAxes[i]);
    }
  }
  const std::vector<double> th = thrusts(t);
  for (std::size_t k = 0; k < th.size(); ++k) {
    if (std::isfinite(th[k]) &&
        at_limit(MessageKind::kThrusterSetpoints, "thrust_0", th[k])) {  // same range for all
      out.push_back("thrust_" + std::to_string(k));
    }
  }
  return out;
}

std::string restart_notice(const Console& c) {
  if (c.firmware_restarts().empty()) {
    return "";
  }
  const FirmwareRestart& r = c.firmware_restarts().back();
  const Telemetry& t = c.telemetry();
  std::string s =
      fmt("auv-fw restarted %s ago (uptime %u s -> %u s): it came back disarmed",
          age_text(age_ms(c.now(), r.time_ns)).c_str(), static_cast<unsigned>(r.uptime_before_s),
          static_cast<unsigned>(r.uptime_after_s));
  if (t.status.msg) {
    s += " with its configured controller " + controller_name(t.status.msg->controller);
    if (r.controller_before && *r.controller_before != t.status.msg->controller) {
      s += "; the selection " + controller_name(*r.controller_before) +
           " made before is lost: select it again";
    }
  }
  return s;
}

}  // namespace

namespace {

/// status_json's mode, controller and failsafe members (each starting with a comma).
std::string json_mode_and_faults(const Telemetry& t, std::int64_t now) {
  std::string j;
  if (t.status.msg) {
    const ControllerStatus& s = *t.status.msg;
    j += ",\"mode\":\"" + mode_name(s.mode) + "\",\"controller\":\"" +
         controller_name(s.controller) + "\"";
    j += ",\"trajectory\":" + std::to_string(s.trajectory_id) +
         ",\"step_index\":" + std::to_string(s.step_index) +
         ",\"loop_time_us\":" + std::to_string(s.loop_time_us) +
         ",\"status_age_ms\":" + json_number(age_ms(now, t.status.time_ns));
  } else {
    j += ",\"mode\":null,\"controller\":null";
  }
  j += ",\"active_causes\":[";
  bool first_cause = true;
  for (const ActiveCause& a : active_causes(t, now)) {
    j += std::string(first_cause ? "" : ",") + "{\"cause\":" + json_string(a.name) +
         ",\"age_s\":" + json_number(a.age_s) + "}";
    first_cause = false;
  }
  j += "],\"latched_causes\":" + (t.failsafe.msg
                                      ? json_string(causes_text(t.failsafe.msg->latched_causes))
                                      : std::string("null"));
  if (t.faults.msg) {
    const ControllerFaults& f = *t.faults.msg;
    j += ",\"failsafe_causes\":\"" + causes_text(f.failsafe_reason) + "\"";
    j += ",\"faults\":{\"failsafe_reason\":" + std::to_string(f.failsafe_reason) +
         ",\"overrun_count\":" + std::to_string(f.overrun_count) +
         ",\"rx_reject_count\":" + std::to_string(f.rx_reject_count) +
         ",\"stale_sensor_count\":" + std::to_string(f.stale_sensor_count) +
         ",\"nonfinite_count\":" + std::to_string(f.nonfinite_count) +
         ",\"saturated_mask\":" + std::to_string(f.saturated_mask) + "}";
  } else {
    j += ",\"failsafe_causes\":null,\"faults\":null";
  }
  return j;
}

/// status_json's controller, thruster and loop-timing members.
std::string json_telemetry(const Telemetry& t) {
  std::string j;
  j += ",\"sigma\":" + (t.sigma.msg ? json_array(t.sigma.msg->sigma) : std::string("null"));
  j += ",\"error\":" + (t.error.msg ? json_array(t.error.msg->error) : std::string("null"));
  j += ",\"thrust_n\":" + json_array(thrusts(t));
  std::string clip = "[";
  for (const std::string& name : clipped(t)) {
    clip += (clip.size() > 1 ? "," : "") + json_string(name);
  }
  j += ",\"clipped\":" + clip + "]";
  std::vector<double> esc_thrust(kThrusterCount, std::nan(""));
  std::vector<double> esc_current(kThrusterCount, std::nan(""));
  std::vector<double> esc_faults(kThrusterCount, std::nan(""));
  for (std::size_t i = 0; i < t.thrusters.size(); ++i) {
    if (const auto& msg = t.thrusters[i].msg; msg) {
      esc_thrust[i] = msg->thrust_n;
      esc_current[i] = msg->current_a;
      esc_faults[i] = msg->fault_flags;
    }
  }
  j += ",\"esc_thrust_n\":" + json_array(esc_thrust) +
       ",\"esc_current_a\":" + json_array(esc_current) +
       ",\"esc_faults\":" + json_array(esc_faults);
  const auto& setpoints0 = t.setpoints[0].msg;
  j += ",\"armed\":" + std::string(!setpoints0 ? "null" : (setpoints0->armed ? "true" : "false"));
  if (t.timing.msg) {
    const LoopTiming& l = *t.timing.msg;
    j += ",\"loop_timing\":{\"jitter_mean_us\":" + std::to_string(l.jitter_mean_us) +
         ",\"jitter_max_us\":" + std::to_string(l.jitter_max_us) +
         ",\"compute_mean_us\":" + std::to_string(l.compute_mean_us) +
         ",\"compute_max_us\":" + std::to_string(l.compute_max_us) + "}";
  } else {
    j += ",\"loop_timing\":null";
  }
  return j;
}

/// status_json's sensors, nodes, restarts and console members; the object is left open.
std::string json_links(const Console& c) {
  const Telemetry& t = c.telemetry();
  const std::int64_t now = c.now();
  std::string j;
  j += ",\"sensors\":{";
  bool first = true;
  for (const SensorView& s : sensors(t)) {
    j += std::string(first ? "" : ",") + "\"" + s.name + "\":";
    first = false;
    const double age = age_ms(now, s.time_ns);
    j += s.seen ? "{\"valid\":" + std::string(s.valid ? "true" : "false") +
                      ",\"age_ms\":" + json_number(age) +
                      ",\"stale\":" + (age > s.stale_ms ? "true" : "false") + "}"
                : std::string("null");
  }
  j += "},\"nodes\":{";
  first = true;
  for (std::size_t n = 0; n < t.heartbeats.size(); ++n) {
    const auto& hb = t.heartbeats[n];
    if (!hb.msg) {
      continue;
    }
    const double age = age_ms(now, hb.time_ns);
    j += std::string(first ? "" : ",") + "\"" + node_name(n) + "\":{\"state\":\"" +
         value_name(MessageKind::kHeartbeat, "state", static_cast<std::int64_t>(hb.msg->state)) +
         "\",\"health\":\"" +
         value_name(MessageKind::kHeartbeat, "health", static_cast<std::int64_t>(hb.msg->health)) +
         "\",\"uptime_s\":" + std::to_string(hb.msg->uptime_s) + ",\"age_ms\":" + json_number(age) +
         ",\"stale\":" + (age > heartbeat_stale_ms(n) ? "true" : "false") + "}";
    first = false;
  }
  const std::string notice = restart_notice(c);
  j += "},\"firmware_restarts\":" + std::to_string(c.firmware_restarts().size()) +
       ",\"notice\":" + (notice.empty() ? "null" : json_string(notice));
  j += ",\"console\":{\"heartbeat\":\"" +
       std::string(c.sending_heartbeat()   ? "sending"
                   : c.foreign_heartbeat() ? "other_topside"
                                           : "listening") +
       "\",\"heartbeats_sent\":" + std::to_string(c.heartbeats_sent()) +
       ",\"commands_sent\":" + std::to_string(c.commands_sent()) + ",\"rx_rejected\":{";
  for (std::size_t r = 1; r < kRejectReasonCount; ++r) {
    const auto reason = static_cast<RejectReason>(r);
    j += std::string(r > 1 ? "," : "") + "\"" + std::string(to_string(reason)) +
         "\":" + std::to_string(c.receiver().rejected(reason));
  }
  j += "}}";
  return j;
}

}  // namespace

std::string status_json(const Console& c) {
  const Telemetry& t = c.telemetry();
  const std::int64_t now = c.now();
  std::string j = "{\"interface\":" + json_string(c.interface());
  j += ",\"time_s\":" + json_number(static_cast<double>(now - c.start_ns()) * 1e-9);
  j += json_mode_and_faults(t, now);
  j += json_telemetry(t);
  j += json_links(c);
  j += "}";
  return j;
}

namespace {

/// The watch screen's mode, failsafe and firmware-rejects lines.
void screen_mode_and_faults(const Telemetry& t, std::int64_t now, std::vector<std::string>& l) {
  if (t.status.msg) {
    const ControllerStatus& s = *t.status.msg;
    const double age = age_ms(now, t.status.time_ns);
    const MessageSpec* spec = find_spec(MessageKind::kControllerStatus, 0);
    const bool stale = spec != nullptr && age > kStaleHeartbeatPeriods * spec->cycle_time_ms;
    l.push_back(fmt("mode        %-12s controller %-13s trajectory %u  step %u  (%s%s ago)",
                    mode_name(s.mode).c_str(), controller_name(s.controller).c_str(),
                    static_cast<unsigned>(s.trajectory_id), static_cast<unsigned>(s.step_index),
                    stale ? "STALE, " : "", age_text(age).c_str()));
  } else {
    l.push_back("mode        (no ControllerStatus from auv-fw yet)");
  }
  if (t.faults.msg) {
    const ControllerFaults& f = *t.faults.msg;
    std::string health;
    if (const auto& fw = t.heartbeats[static_cast<std::size_t>(NodeId::kFirmware)].msg; fw) {
      health = fw->health == Health::kWarning
                   ? "   firmware health warning: a failsafe trigger is active (arm is refused "
                     "with its causes)"
                   : "";
    }
    l.push_back(fmt("failsafe    active causes %s   latched %s   saturated axes mask 0x%X%s",
                    active_causes_text(active_causes(t, now)).c_str(),
                    (t.failsafe.msg ? causes_text(t.failsafe.msg->latched_causes)
                                    : causes_text(f.failsafe_reason))
                        .c_str(),
                    static_cast<unsigned>(f.saturated_mask), health.c_str()));
    l.push_back(
        fmt("rejects     firmware: rx_reject %u  overrun %u  stale_sensor %u  nonfinite %u",
            static_cast<unsigned>(f.rx_reject_count), static_cast<unsigned>(f.overrun_count),
            static_cast<unsigned>(f.stale_sensor_count), static_cast<unsigned>(f.nonfinite_count)));
  } else {
    l.push_back("failsafe    (no ControllerFaults yet)");
    l.push_back("rejects     firmware: -");
  }
}

/// The watch screen's console-rejects, nodes and sensors lines.
void screen_links(const Console& c, std::vector<std::string>& l) {
  const Telemetry& t = c.telemetry();
  const std::int64_t now = c.now();
  std::string rej = "            console:";
  for (std::size_t r = 1; r < kRejectReasonCount; ++r) {
    const auto reason = static_cast<RejectReason>(r);
    rej += fmt(" %.*s %llu", static_cast<int>(to_string(reason).size()), to_string(reason).data(),
               static_cast<unsigned long long>(c.receiver().rejected(reason)));
  }
  l.push_back(rej);
  std::string nodes = "nodes      ";
  for (std::size_t n = 0; n < t.heartbeats.size(); ++n) {
    const auto& hb = t.heartbeats[n];
    if (!hb.msg) {
      continue;
    }
    const double age = age_ms(now, hb.time_ns);
    const std::string state =
        value_name(MessageKind::kHeartbeat, "state", static_cast<int>(hb.msg->state)) + "/" +
        value_name(MessageKind::kHeartbeat, "health", static_cast<int>(hb.msg->health));
    nodes += " " + node_name(n) + " " +
             (age > heartbeat_stale_ms(n) ? "STALE " + age_text(age) + " (last " + state + ")"
                                          : state + " (" + age_text(age) + ")");
  }
  nodes += c.sending_heartbeat()   ? "   [this console sends the topside heartbeat]"
           : c.foreign_heartbeat() ? "   [another topside sends the heartbeat]"
                                   : "   [listening before sending the topside heartbeat]";
  l.push_back(nodes);
  std::string sens = "sensors    ";
  for (const SensorView& s : sensors(t)) {
    const double age = age_ms(now, s.time_ns);
    sens += std::string(" ") + s.name + " ";
    if (!s.seen) {
      sens += "-";
    } else if (age > s.stale_ms) {
      sens += "STALE " + age_text(age);
    } else {
      sens += std::string(s.valid ? "ok" : "INVALID") + " " + age_text(age);
    }
  }
  l.push_back(sens);
}

/// The watch screen's controller, thruster, ESC and loop-timing lines.
void screen_telemetry(const Telemetry& t, std::vector<std::string>& l) {
  const std::vector<std::string> clip = clipped(t);
  const auto is_clipped = [&clip](const std::string& name) {
    return std::find(clip.begin(), clip.end(), name) != clip.end();
  };
  l.push_back("                    x          y          z        yaw");
  static constexpr std::array<const char*, 4> kAxes{"x", "y", "z", "yaw"};
  const auto row4 = [&](const char* label, const char* prefix, const auto& latest,
                        const auto& values) {
    if (!latest.msg) {
      return fmt("%-16s   -", label);
    }
    std::string row = fmt("%-16s", label);
    for (std::size_t i = 0; i < 4; ++i) {
      row += fmt(" %9.3f%s", values(*latest.msg)[i],
                 is_clipped(std::string(prefix) + kAxes[i]) ? "*" : " ");
    }
    return row;
  };
  l.push_back(row4("sigma (m/s,rad/s)", "sigma_", t.sigma,
                   [](const ControllerSigma& m) { return m.sigma; }));
  l.push_back(
      row4("error (m,rad)", "error_", t.error, [](const ControllerError& m) { return m.error; }));
  const std::vector<double> th = thrusts(t);
  const auto& setpoints0 = t.setpoints[0].msg;
  std::string thr = fmt("thrust N (%s)", !setpoints0 ? "-" : (setpoints0->armed ? "armed" : "off"));
  for (std::size_t k = 0; k < th.size(); ++k) {
    thr += std::isfinite(th[k])
               ? fmt(" %7.1f%s", th[k], is_clipped("thrust_" + std::to_string(k)) ? "*" : "")
               : std::string("       -");
  }
  l.push_back(thr);
  std::string esc = "esc thrust N     ";
  std::string cur = "esc current A    ";
  std::uint8_t esc_faults = 0;
  for (const auto& th_latest : t.thrusters) {
    if (th_latest.msg) {
      esc += fmt(" %7.1f", th_latest.msg->thrust_n);
      cur += fmt(" %7.2f", th_latest.msg->current_a);
      esc_faults = static_cast<std::uint8_t>(esc_faults | th_latest.msg->fault_flags);
    } else {
      esc += "       -";
      cur += "       -";
    }
  }
  l.push_back(esc);
  l.push_back(cur + fmt("   faults 0x%02X", static_cast<unsigned>(esc_faults)));
  if (t.timing.msg) {
    const LoopTiming& lt = *t.timing.msg;
    l.push_back(
        fmt("loop timing jitter mean %u us max %u us   compute mean %u us max %u us",
            static_cast<unsigned>(lt.jitter_mean_us), static_cast<unsigned>(lt.jitter_max_us),
            static_cast<unsigned>(lt.compute_mean_us), static_cast<unsigned>(lt.compute_max_us)));
  } else {
    l.push_back("loop timing (no LoopTiming yet; 1 Hz)");
  }
  if (!clip.empty()) {
    l.push_back("* at the wire's range limit: the true value is at least this large");
  }
}

}  // namespace

std::vector<std::string> status_screen(const Console& c, const std::string& clock) {
  std::vector<std::string> l;
  l.push_back(fmt("auv-topside  %s  %s", c.interface().c_str(), clock.c_str()));
  if (const std::string notice = restart_notice(c); !notice.empty()) {
    l.push_back("NOTICE      " + notice);
  }
  screen_mode_and_faults(c.telemetry(), c.now(), l);
  screen_links(c, l);
  screen_telemetry(c.telemetry(), l);
  return l;
}

// ---------------------------------------------------------------------------------------------
// The command line's actions
// ---------------------------------------------------------------------------------------------

std::optional<auth::Key> read_key_file(const std::string& path, std::string& error) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) {
    error = "--key-file " + path + ": " + std::strerror(errno);
    return std::nullopt;
  }
  char buf[128];
  const std::size_t n = std::fread(buf, 1, sizeof(buf), f);
  std::fclose(f);
  std::string text(buf, n);
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back())) != 0) {
    text.pop_back();
  }
  std::optional<auth::Key> key = auth::parse_key_hex(text);
  if (!key) {
    error = "--key-file " + path + ": must hold 32 hex digits (a 128-bit key) and nothing else";
  }
  return key;
}

namespace {

void print_snapshot(const Console& c, const ViewOptions& view, const std::string& clock,
                    std::uint64_t shown, std::FILE* out) {
  if (view.json) {
    std::fprintf(out, "%s\n", status_json(c).c_str());
  } else if (view.ansi) {
    std::fputs("\x1b[H", out);
    for (const std::string& line : status_screen(c, clock)) {
      std::fprintf(out, "%s\x1b[K\n", line.c_str());
    }
    std::fputs("\x1b[J", out);
  } else {
    if (shown > 1) {
      std::fputs("\n", out);
    }
    for (const std::string& line : status_screen(c, clock)) {
      std::fprintf(out, "%s\n", line.c_str());
    }
  }
  std::fflush(out);
}

}  // namespace

int run_view(Console& c, const ViewOptions& view, const std::function<std::string()>& clock,
             std::FILE* out, std::FILE* err) {
  const std::int64_t t0 = c.start_ns();
  const auto to_ns = [](double s) { return static_cast<std::int64_t>(s * 1e9); };
  const std::int64_t end_ns = view.duration_s > 0.0 ? t0 + to_ns(view.duration_s) : 0;
  std::string error;
  if (!c.wait_first_status(t0 + to_ns(c.options().timeout_s), error)) {
    std::fprintf(err, "auv-topside: %s\n", error.c_str());
    return 1;
  }
  std::uint64_t shown = 0;
  std::int64_t next_ns = c.now() + to_ns(std::max(view.period_s, kFirstSnapshot_s));
  if (view.ansi) {
    std::fputs("\x1b[2J", out);
  }
  while (!c.stop_requested() && (view.count == 0 || shown < view.count) &&
         (end_ns == 0 || c.now() < end_ns)) {
    if (!c.pump(20)) {
      std::fprintf(err, "auv-topside: %s\n", c.send_error().c_str());
      return 1;
    }
    if (c.now() < next_ns) {
      continue;
    }
    next_ns += to_ns(view.period_s);
    ++shown;
    print_snapshot(c, view, clock(), shown, out);
  }
  return 0;
}

int run_operator_command(Console& c, const CommandRequest& req, bool json, std::FILE* out,
                         std::FILE* err) {
  const std::int64_t deadline =
      c.start_ns() + static_cast<std::int64_t>(c.options().timeout_s * 1e9);
  std::string error;
  if (!c.wait_first_status(deadline, error)) {
    std::fprintf(err, "auv-topside: %s\n", error.c_str());
    return 1;
  }
  if (c.options().key && !c.wait_firmware_time(deadline)) {
    std::fprintf(err,
                 "auv-topside: no two consecutive TimeSync frames (0x011) from auv-fw on %s "
                 "within %g s: an authenticated command needs the firmware's time for its "
                 "freshness\n",
                 c.interface().c_str(), c.options().timeout_s);
    return 1;
  }
  const CommandRun run = run_command(c, req, deadline);
  const CommandReport report = report_command(c, run, json);
  std::fputs(report.stderr_text.c_str(), err);
  std::fputs(report.stdout_text.c_str(), out);
  std::fflush(out);
  return report.exit_code;
}

}  // namespace auv::topside
