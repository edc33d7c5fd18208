// auv-topside: the bench operator's console on a SocketCAN bus. Sends the operator commands
// (arm, disarm, select CONTROLLER, start, hold), waits for the firmware's acknowledgement in
// ControllerStatus, and shows the vehicle's live status (status, watch).
//
//   auv-topside --interface can0 arm
//   auv-topside --interface can0 select gsta_tde
//   auv-topside --interface can0 watch            (one screen, refreshed in place, ^C quits)
//   auv-topside --interface vcan0 --json status   (one JSON object, for scripts)
//
// Contracts (docs/hal.md, "auv-topside"):
//   - Every frame goes through hal's codec (proto::TxCounters), so CRC and rolling counters are
//     those of the protocol. While it runs, the tool is the topside node: it sends
//     HeartbeatTopside (node 2, 0x702) every second (the first one twice, see maybe_heartbeat),
//     and stays silent while another topside heartbeat is on the bus (a second console, e.g. a
//     `watch` kept open) until none has been heard for 1.5 s, so two consoles do not interleave
//     two counter sequences on 0x702.
//   - Acknowledgement: a command succeeds when a ControllerStatus received after it was sent shows
//     the state it asks for (arm: mode armed_hold or tracking; disarm: disarmed; select C:
//     disarmed with controller C; start: tracking; hold: armed_hold). Arming is the firmware's
//     handshake (arm_sequence(); docs/protocol.md, "Command authority"): arm request, the
//     firmware's CommandReply challenge, arm confirm with its nonce. A CommandReply refusing the
//     command ends the wait at once and its reason is printed.
//   - Each process is a new sender on 0x020; the Command link refuses only a repeat of the last
//     counter (a 1 in 16 chance for a new process's first frame). When the firmware's
//     ControllerFaults.rx_reject_count rises after the send without the acknowledgement, or
//     kResendAfterStatusFrames statuses pass without it, the command is sent once more with the
//     next counter, which the receiver then accepts. A command the firmware refuses for its mode
//     is therefore sent, and refused, twice. An accepted command is acknowledged by the status of
//     the step that applied it (ControllerFaults of that step comes just before), so it is resent
//     only if a rejection of another frame is reported in an earlier step after the send; the
//     resend then lands in the same or the next step, which is harmless for every command.
//   - Exit status: 0 acknowledged / done; 1 refused or not acknowledged within --timeout-s, no
//     ControllerStatus, or a bus error; 2 bad usage or input (including every CLI parse error).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "auv/hal/authority.hpp"
#include "auv/hal/cli.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/link_receiver.hpp"
#include "auv/hal/protocol_codec.hpp"
#include "auv/hal/socketcan_bus.hpp"
#include "auv/hal/time.hpp"

namespace {
using namespace auv::hal;
using namespace auv::hal::proto;

/// Topside heartbeat period (the protocol's cycle time for 0x702).
constexpr std::int64_t kHeartbeatPeriod_ns = 1000 * kNsPerMs;
/// Another topside's heartbeat seen within this long keeps ours silent (1.5 periods).
constexpr std::int64_t kForeignHeartbeatHold_ns = 1500 * kNsPerMs;
/// ControllerStatus frames after a send without the acknowledgement before the one resend: the
/// firmware applies a command at the start of the step after it arrived and reports at that
/// step's end, so two statuses suffice on a healthy loop; four leave margin for a slow host.
constexpr int kResendAfterStatusFrames = 4;
/// watch: the first snapshot comes after at least this long, so the 1 Hz messages are in it.
constexpr double kFirstSnapshot_s = 1.1;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

// Failsafe cause bits of ControllerFaults.failsafe_reason, as defined by the firmware
// (firmware/include/auv/firmware/mode_manager.hpp, FailsafeCause); hal/ does not depend on it.
constexpr std::array<std::string_view, 4> kFailsafeCauseNames{
    "topside_heartbeat", "simulator_heartbeat", "sensor", "non_finite"};

std::string value_name(MessageKind kind, std::string_view signal, std::int64_t raw) {
  for (const ValueName& n : value_names(kind, signal)) {
    if (n.raw == raw) {
      return std::string(n.name);
    }
  }
  return std::to_string(raw);
}
std::string mode_name(VehicleMode m) {
  return value_name(MessageKind::kControllerStatus, "mode", static_cast<std::int64_t>(m));
}
std::string controller_name(ControllerId c) {
  return value_name(MessageKind::kControllerStatus, "controller", c);
}
std::string causes_text(std::uint8_t mask) {
  std::string out;
  for (std::size_t i = 0; i < kFailsafeCauseNames.size(); ++i) {
    if ((mask & (1U << i)) != 0) {
      out += out.empty() ? "" : ",";
      out += kFailsafeCauseNames[i];
    }
  }
  return out.empty() ? "none" : out;
}

std::string json_escape(std::string_view s) {
  std::string out;
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}
std::string json_number(double v) {
  if (!std::isfinite(v)) {
    return "null";
  }
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

/// Latest value of one message and when it arrived (monotonic ns).
template <typename M>
struct Latest {
  std::optional<M> msg;
  std::int64_t time_ns = 0;
  std::uint64_t count = 0;
  void set(const M& m, std::int64_t t) {
    msg = m;
    time_ns = t;
    ++count;
  }
};

/// Everything the console has heard, message by message.
struct Telemetry {
  Latest<ControllerStatus> status;
  Latest<ControllerSigma> sigma;
  Latest<ControllerError> error;
  Latest<ControllerFaults> faults;
  Latest<LoopTiming> timing;
  std::array<Latest<ThrusterSetpoints>, kSetpointGroups> setpoints;
  std::array<Latest<ThrusterTelemetry>, kThrusterCount> thrusters;
  std::array<Latest<Heartbeat>, kNodeCount> heartbeats;
  Latest<Ahrs> ahrs;
  Latest<AhrsMotion> ahrs_motion;
  Latest<PressureDepth> depth;
  Latest<DvlVelocity> dvl;
  Latest<PositionFix> position;
  Latest<CommandReply> reply;  ///< the firmware's answer to the latest Command it processed
};

struct Options {
  std::string interface = "can0";
  double timeout_s = 2.0;
  bool json = false;
  /// Authenticated mode (--key-file): every Command is sealed with a MAC and a freshness value.
  std::optional<auth::Key> key;
};

enum class Exit : int { kOk = 0, kFailed = 1, kUsage = 2 };

/// The topside node on one bus: receives and decodes everything, keeps the heartbeat going,
/// sends commands and waits for their acknowledgement.
class Console {
 public:
  explicit Console(const Options& opt) : opt_(opt), rx_(LinkReceiverConfig{15, true}) {}

  bool open(std::string& error) {
    SocketCanConfig cfg;
    cfg.interface = opt_.interface;
    start_ns_ = monotonic_ns();
    return bus_.open(cfg, error);
  }

  /// Receive for up to `budget_ms` (returns earlier once something arrived and was handled),
  /// sending the heartbeat when due. false on a bus error that stops the tool.
  bool pump(int budget_ms) {
    maybe_heartbeat();
    if (!bus_.wait_readable(budget_ms)) {
      maybe_heartbeat();
      return !send_failed_;
    }
    RxFrame f;
    while (bus_.receive(f)) {
      handle(f.frame, monotonic_ns());
    }
    maybe_heartbeat();
    return !send_failed_;
  }

  /// Pump until a ControllerStatus that arrived after `after_ns` satisfies `pred(telemetry)`, or
  /// the deadline passes (false; also false on a bus error).
  template <typename Pred>
  bool wait_for(std::int64_t deadline_ns, std::int64_t after_ns, Pred pred) {
    std::uint64_t seen = tel_.status.count;
    while (g_stop == 0 && monotonic_ns() < deadline_ns) {
      const auto left_ms = static_cast<int>((deadline_ns - monotonic_ns()) / kNsPerMs);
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

  /// Waits for the first ControllerStatus; false (with a message) when none comes in time.
  bool wait_first_status(std::int64_t deadline_ns, std::string& error) {
    if (wait_for(deadline_ns, 0, [](const Telemetry&) { return true; })) {
      return true;
    }
    error = send_failed_
                ? send_error_
                : "no ControllerStatus (0x400) from auv-fw on " + opt_.interface + " within " +
                      json_number(opt_.timeout_s) + " s: is the firmware running on this bus?";
    return false;
  }

  struct Outcome {
    bool ok = false;
    bool resent = false;
    std::string error;  ///< bus error; empty when the acknowledgement just did not come
    /// The firmware's CommandReply to this command, when one came after it was sent: a
    /// challenge (an arm request's acknowledgement) or the reason it was refused.
    std::optional<CommandReply> reply;
  };

  /// Send one command and wait for the state it asks for, resending once with the next counter
  /// after kResendAfterStatusFrames statuses without it (see the header comment).
  template <typename Pred>
  Outcome command(const Command& cmd, Pred acknowledged, std::int64_t deadline_ns) {
    Outcome out;
    if (!send(cmd, out.error)) {
      return out;
    }
    std::int64_t sent_ns = monotonic_ns();
    std::uint64_t seen = tel_.status.count;
    const bool have_rejects = tel_.faults.msg.has_value();
    const std::uint16_t rejects_before = have_rejects ? tel_.faults.msg->rx_reject_count : 0;
    int statuses = 0;
    while (g_stop == 0 && monotonic_ns() < deadline_ns) {
      const auto left_ms = static_cast<int>((deadline_ns - monotonic_ns()) / kNsPerMs);
      if (!pump(std::clamp(left_ms, 1, 50))) {
        out.error = send_error_;
        return out;
      }
      if (tel_.status.count == seen) {
        continue;
      }
      seen = tel_.status.count;
      if (tel_.status.time_ns <= sent_ns) {
        continue;
      }
      if (acknowledged(tel_)) {
        out.ok = true;
        return out;
      }
      // The firmware's CommandReply (sent in the step that processed the command, before its
      // ControllerStatus): a challenge acknowledges an arm request; a refusal ends the wait.
      if (tel_.reply.msg && tel_.reply.time_ns > sent_ns &&
          tel_.reply.msg->command == cmd.command) {
        out.reply = tel_.reply.msg;
        const CommandOutcome o = tel_.reply.msg->outcome;
        if (o == CommandOutcome::kChallenge) {
          out.ok = true;
          return out;
        }
        if (o != CommandOutcome::kAccepted) {
          return out;
        }
      }
      // The firmware sends ControllerFaults just before ControllerStatus: a rise in its
      // rx_reject_count in this step, without the acknowledgement, is the link check refusing
      // the frame, so the resend need not wait.
      const bool link_refused = have_rejects && tel_.faults.msg && tel_.faults.time_ns > sent_ns &&
                                tel_.faults.msg->rx_reject_count != rejects_before;
      if (!out.resent && (link_refused || ++statuses >= kResendAfterStatusFrames)) {
        if (!send(cmd, out.error)) {
          return out;
        }
        out.resent = true;
        sent_ns = monotonic_ns();
      }
    }
    return out;
  }

  const Telemetry& telemetry() const { return tel_; }
  const LinkReceiver& receiver() const { return rx_; }
  const BusStats stats() const { return bus_.stats(); }
  bool sending_heartbeat() const { return !foreign_topside(monotonic_ns()); }
  std::uint64_t heartbeats_sent() const { return heartbeats_sent_; }
  const std::string& interface() const { return opt_.interface; }
  std::int64_t start_ns() const { return start_ns_; }
  const std::string& send_error() const { return send_error_; }

  /// Authenticated mode: pump until two consecutive TimeSyncs gave the firmware's time (the
  /// freshness of a sealed Command). false when none came before the deadline.
  bool wait_firmware_time(std::int64_t deadline_ns) {
    while (!fw_offset_known_ && g_stop == 0 && monotonic_ns() < deadline_ns) {
      if (!pump(50)) {
        return false;
      }
    }
    return fw_offset_known_;
  }

  /// Send one Command frame through the codec; false with a message on a bus error. With a key,
  /// the frame is sealed (docs/protocol.md, "Authenticated mode"): freshness = the firmware's
  /// time in ms (from TimeSync), strictly increasing; an arm confirm's `auth` holds the nonce on
  /// entry, and the MAC covers it.
  bool send(const Command& plain, std::string& error) {
    Command cmd = plain;
    if (opt_.key) {
      auto fv = static_cast<std::uint32_t>((monotonic_ns() + fw_offset_ns_) / kNsPerMs);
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

 private:
  bool foreign_topside(std::int64_t now_ns) const {
    const auto& hb = tel_.heartbeats[static_cast<std::size_t>(NodeId::kTopside)];
    return hb.count != 0 && now_ns - hb.time_ns < kForeignHeartbeatHold_ns;
  }

  void maybe_heartbeat() {
    const std::int64_t now = monotonic_ns();
    if (foreign_topside(now) ||
        (heartbeats_sent_ != 0 && now - last_hb_ns_ < kHeartbeatPeriod_ns)) {
      return;
    }
    Heartbeat hb;
    hb.node_id = static_cast<std::uint8_t>(NodeId::kTopside);
    hb.state = NodeState::kOperational;
    hb.uptime_s = static_cast<std::uint32_t>((now - start_ns_) / kNsPerS);
    hb.health = Health::kOk;
    const BusStats st = bus_.stats();
    hb.rx_error_count = static_cast<std::uint8_t>(
        std::min<std::uint64_t>(st.rx_errors + st.rx_drops + rx_.rejected_total(), 255U));
    hb.tx_error_count =
        static_cast<std::uint8_t>(std::min<std::uint64_t>(st.tx_errors + st.tx_no_space, 255U));
    last_hb_ns_ = now;
    // A new sender on 0x702: the firmware's LinkReceiver may refuse the first frame for its
    // counter (repeated or skipped against the previous console's) and restarts the sequence on
    // it, so the first heartbeat goes out twice and the second one is always accepted.
    const int frames = heartbeats_sent_ == 0 ? 2 : 1;
    for (int i = 0; i < frames; ++i) {
      const Encoded e = tx_.encode(hb);
      if (e.status == EncodeStatus::kOk && send_frame(e.frame)) {
        ++heartbeats_sent_;
      }
    }
  }

  /// Send with a short retry on a full queue; a bus that refuses the frame stops the tool.
  bool send_frame(const CanFrame& frame) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const SendResult r = bus_.send(frame);
      if (r == SendResult::kSent) {
        return true;
      }
      if (r == SendResult::kError) {
        break;
      }
      ::usleep(5000);
    }
    send_failed_ = true;
    send_error_ = "cannot send on " + opt_.interface + " (errno " +
                  std::to_string(bus_.stats().last_errno) + ": " +
                  std::strerror(bus_.stats().last_errno) + "); is the interface up?";
    return false;
  }

  void handle(const CanFrame& frame, std::int64_t now) {
    const AnyDecoded d = rx_.accept(frame);
    if (!d.ok()) {
      return;
    }
    const AnyMessage& m = d.msg;
    if (const auto* s = std::get_if<ControllerStatus>(&m)) {
      tel_.status.set(*s, now);
    } else if (const auto* sg = std::get_if<ControllerSigma>(&m)) {
      tel_.sigma.set(*sg, now);
    } else if (const auto* er = std::get_if<ControllerError>(&m)) {
      tel_.error.set(*er, now);
    } else if (const auto* fa = std::get_if<ControllerFaults>(&m)) {
      tel_.faults.set(*fa, now);
    } else if (const auto* lt = std::get_if<LoopTiming>(&m)) {
      tel_.timing.set(*lt, now);
    } else if (const auto* sp = std::get_if<ThrusterSetpoints>(&m)) {
      if (sp->group < tel_.setpoints.size()) {
        tel_.setpoints[sp->group].set(*sp, now);
      }
    } else if (const auto* tt = std::get_if<ThrusterTelemetry>(&m)) {
      if (d.spec->instance < tel_.thrusters.size()) {
        tel_.thrusters[d.spec->instance].set(*tt, now);
      }
    } else if (const auto* hb = std::get_if<Heartbeat>(&m)) {
      if (hb->node_id < tel_.heartbeats.size()) {
        tel_.heartbeats[hb->node_id].set(*hb, now);
      }
    } else if (const auto* a = std::get_if<Ahrs>(&m)) {
      tel_.ahrs.set(*a, now);
    } else if (const auto* am = std::get_if<AhrsMotion>(&m)) {
      tel_.ahrs_motion.set(*am, now);
    } else if (const auto* p = std::get_if<PressureDepth>(&m)) {
      tel_.depth.set(*p, now);
    } else if (const auto* v = std::get_if<DvlVelocity>(&m)) {
      tel_.dvl.set(*v, now);
    } else if (const auto* pf = std::get_if<PositionFix>(&m)) {
      tel_.position.set(*pf, now);
    } else if (const auto* cr = std::get_if<CommandReply>(&m)) {
      tel_.reply.set(*cr, now);
    } else if (const auto* ts = std::get_if<TimeSync>(&m)) {
      // Two-step: this frame carries the firmware time of the previous one, received at
      // ts_rx_ns_ on this console's clock.
      if (ts->previous_valid && ts_seen_ &&
          ts->sequence == (ts_sequence_ + 1U) % kTimeSyncSequenceModulo) {
        fw_offset_ns_ = static_cast<std::int64_t>(ts->previous_time_us) * 1000 - ts_rx_ns_;
        fw_offset_known_ = true;
      }
      ts_seen_ = true;
      ts_sequence_ = ts->sequence;
      ts_rx_ns_ = now;
    }
  }

  Options opt_;
  SocketCanBus bus_;
  LinkReceiver rx_;
  TxCounters tx_;
  Telemetry tel_;
  std::int64_t start_ns_ = 0;
  std::int64_t last_hb_ns_ = 0;
  std::uint64_t heartbeats_sent_ = 0;
  std::uint64_t commands_sent_ = 0;
  bool send_failed_ = false;
  std::string send_error_;
  bool ts_seen_ = false;
  std::uint8_t ts_sequence_ = 0;
  std::int64_t ts_rx_ns_ = 0;
  bool fw_offset_known_ = false;
  std::int64_t fw_offset_ns_ = 0;  ///< firmware time = this console's monotonic time + offset
  bool freshness_used_ = false;
  std::uint32_t last_freshness_ = 0;
};

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// Status: one snapshot as JSON or as a screen of text
// ---------------------------------------------------------------------------------------------

double age_ms(std::int64_t now_ns, std::int64_t t_ns) {
  return static_cast<double>(now_ns - t_ns) / static_cast<double>(kNsPerMs);
}

std::string node_name(std::size_t node) {
  const MessageSpec* spec = find_spec(MessageKind::kHeartbeat, static_cast<std::uint8_t>(node));
  std::string n = spec != nullptr ? std::string(spec->name) : "node" + std::to_string(node);
  if (n.rfind("Heartbeat", 0) == 0) {
    n = n.substr(9);
  }
  for (char& c : n) {
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return n;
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

template <std::size_t N>
std::string json_array(const std::array<double, N>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < N; ++i) {
    s += (i ? "," : "") + json_number(v[i]);
  }
  return s + "]";
}
std::string json_array(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) {
    s += (i ? "," : "") + json_number(v[i]);
  }
  return s + "]";
}

/// (name, valid, reception time, count) of each sensor message the console has seen.
struct SensorView {
  const char* name;
  bool seen;
  bool valid;
  std::int64_t time_ns;
};
std::vector<SensorView> sensors(const Telemetry& t) {
  const auto view = [](const char* name, const auto& l, auto valid) {
    return SensorView{name, l.msg.has_value(), l.msg ? valid(*l.msg) : false, l.time_ns};
  };
  return {view("ahrs", t.ahrs, [](const Ahrs& m) { return m.valid; }),
          view("ahrs_motion", t.ahrs_motion, [](const AhrsMotion& m) { return m.valid; }),
          view("depth", t.depth, [](const PressureDepth& m) { return m.valid; }),
          view("dvl", t.dvl, [](const DvlVelocity& m) { return m.bottom_lock; }),
          view("position", t.position, [](const PositionFix& m) { return m.valid; })};
}

std::string status_json(const Console& c) {
  const Telemetry& t = c.telemetry();
  const std::int64_t now = monotonic_ns();
  std::string j = "{\"interface\":\"" + json_escape(c.interface()) + "\"";
  j += ",\"time_s\":" + json_number(static_cast<double>(now - c.start_ns()) * 1e-9);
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
  j += ",\"sigma\":" + (t.sigma.msg ? json_array(t.sigma.msg->sigma) : std::string("null"));
  j += ",\"error\":" + (t.error.msg ? json_array(t.error.msg->error) : std::string("null"));
  j += ",\"thrust_n\":" + json_array(thrusts(t));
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
  j += ",\"sensors\":{";
  bool first = true;
  for (const SensorView& s : sensors(t)) {
    j += std::string(first ? "" : ",") + "\"" + s.name + "\":";
    first = false;
    j += s.seen ? "{\"valid\":" + std::string(s.valid ? "true" : "false") +
                      ",\"age_ms\":" + json_number(age_ms(now, s.time_ns)) + "}"
                : std::string("null");
  }
  j += "},\"nodes\":{";
  first = true;
  for (std::size_t n = 0; n < t.heartbeats.size(); ++n) {
    const auto& hb = t.heartbeats[n];
    if (!hb.msg) {
      continue;
    }
    j += std::string(first ? "" : ",") + "\"" + node_name(n) + "\":{\"state\":\"" +
         value_name(MessageKind::kHeartbeat, "state", static_cast<std::int64_t>(hb.msg->state)) +
         "\",\"health\":\"" +
         value_name(MessageKind::kHeartbeat, "health", static_cast<std::int64_t>(hb.msg->health)) +
         "\",\"uptime_s\":" + std::to_string(hb.msg->uptime_s) +
         ",\"age_ms\":" + json_number(age_ms(now, hb.time_ns)) + "}";
    first = false;
  }
  j += "},\"console\":{\"heartbeat\":\"" +
       std::string(c.sending_heartbeat() ? "sending" : "other_topside") +
       "\",\"heartbeats_sent\":" + std::to_string(c.heartbeats_sent()) + ",\"rx_rejected\":{";
  for (std::size_t r = 1; r < kRejectReasonCount; ++r) {
    const auto reason = static_cast<RejectReason>(r);
    j += std::string(r > 1 ? "," : "") + "\"" + std::string(to_string(reason)) +
         "\":" + std::to_string(c.receiver().rejected(reason));
  }
  j += "}}}";
  return j;
}

std::string fmt(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* format, ...) {
  char buf[256];
  va_list ap;
  va_start(ap, format);
  std::vsnprintf(buf, sizeof(buf), format, ap);
  va_end(ap);
  return buf;
}

std::string age_text(std::int64_t now, std::int64_t t) {
  const double ms = age_ms(now, t);
  return ms < 10'000.0 ? fmt("%.0f ms", ms) : fmt("%.0f s", ms * 1e-3);
}

std::vector<std::string> status_screen(const Console& c) {
  const Telemetry& t = c.telemetry();
  const std::int64_t now = monotonic_ns();
  std::vector<std::string> l;
  const std::time_t wall = std::time(nullptr);
  char clock[16];
  std::strftime(clock, sizeof(clock), "%H:%M:%S", std::localtime(&wall));
  l.push_back(fmt("auv-topside  %s  %s", c.interface().c_str(), clock));
  if (t.status.msg) {
    const ControllerStatus& s = *t.status.msg;
    l.push_back(fmt("mode        %-12s controller %-13s trajectory %u  step %u  (%s ago)",
                    mode_name(s.mode).c_str(), controller_name(s.controller).c_str(),
                    static_cast<unsigned>(s.trajectory_id), static_cast<unsigned>(s.step_index),
                    age_text(now, t.status.time_ns).c_str()));
  } else {
    l.push_back("mode        (no ControllerStatus from auv-fw yet)");
  }
  if (t.faults.msg) {
    const ControllerFaults& f = *t.faults.msg;
    l.push_back(fmt("failsafe    causes %s   saturated axes mask 0x%X",
                    causes_text(f.failsafe_reason).c_str(),
                    static_cast<unsigned>(f.saturated_mask)));
    l.push_back(
        fmt("rejects     firmware: rx_reject %u  overrun %u  stale_sensor %u  nonfinite %u",
            static_cast<unsigned>(f.rx_reject_count), static_cast<unsigned>(f.overrun_count),
            static_cast<unsigned>(f.stale_sensor_count), static_cast<unsigned>(f.nonfinite_count)));
  } else {
    l.push_back("failsafe    (no ControllerFaults yet)");
    l.push_back("rejects     firmware: -");
  }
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
    if (hb.msg) {
      nodes += " " + node_name(n) + " " +
               value_name(MessageKind::kHeartbeat, "state", static_cast<int>(hb.msg->state)) + "/" +
               value_name(MessageKind::kHeartbeat, "health", static_cast<int>(hb.msg->health)) +
               " (" + age_text(now, hb.time_ns) + ")";
    }
  }
  nodes += c.sending_heartbeat() ? "   [this console sends the topside heartbeat]"
                                 : "   [another topside sends the heartbeat]";
  l.push_back(nodes);
  std::string sens = "sensors    ";
  for (const SensorView& s : sensors(t)) {
    sens += std::string(" ") + s.name + " " +
            (s.seen ? std::string(s.valid ? "ok" : "INVALID") + " " + age_text(now, s.time_ns)
                    : std::string("-"));
  }
  l.push_back(sens);
  l.push_back("                    x         y         z       yaw");
  const auto row4 = [&](const char* label, const auto& latest, const auto& values) {
    if (!latest.msg) {
      return fmt("%-16s   -", label);
    }
    return fmt("%-16s %9.3f %9.3f %9.3f %9.3f", label, values(*latest.msg)[0],
               values(*latest.msg)[1], values(*latest.msg)[2], values(*latest.msg)[3]);
  };
  l.push_back(row4("sigma (m/s,rad/s)", t.sigma, [](const ControllerSigma& m) { return m.sigma; }));
  l.push_back(row4("error (m,rad)", t.error, [](const ControllerError& m) { return m.error; }));
  const std::vector<double> th = thrusts(t);
  const auto& setpoints0 = t.setpoints[0].msg;
  std::string thr = fmt("thrust N (%s)", !setpoints0 ? "-" : (setpoints0->armed ? "armed" : "off"));
  for (const double v : th) {
    thr += std::isfinite(v) ? fmt(" %7.1f", v) : std::string("       -");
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
  return l;
}

// ---------------------------------------------------------------------------------------------
// Commands
// ---------------------------------------------------------------------------------------------

struct CommandRun {
  std::string name;  ///< as typed: arm, disarm, select, start, hold
  std::string expected;
  Console::Outcome outcome;
};

bool in_mode(const Telemetry& t, std::initializer_list<VehicleMode> modes) {
  return t.status.msg && std::find(modes.begin(), modes.end(), t.status.msg->mode) != modes.end();
}

/// The arming sequence (docs/protocol.md, "Command authority"): first let the firmware run two
/// steps after this console's heartbeat (or another topside's) reached it (with
/// heartbeat.require_topside the arm preconditions include it); then send the arm request, wait
/// for the firmware's CommandReply challenge, and answer it with an arm confirm carrying the
/// challenge's nonce; done when ControllerStatus shows armed_hold (tracking if it already was).
Console::Outcome arm_sequence(Console& c, std::int64_t deadline_ns) {
  int steps = 0;
  (void)c.wait_for(deadline_ns, monotonic_ns(), [&](const Telemetry&) { return ++steps >= 2; });
  Command request;
  request.command = CommandCode::kArm;
  Console::Outcome challenge = c.command(
      request, [](const Telemetry&) { return false; }, deadline_ns);
  if (!challenge.ok || !challenge.reply) {
    return challenge;
  }
  Command confirm;
  confirm.command = CommandCode::kArmConfirm;
  confirm.auth = challenge.reply->nonce;
  Console::Outcome armed = c.command(
      confirm,
      [](const Telemetry& t) {
        return in_mode(t, {VehicleMode::kArmedHold, VehicleMode::kTracking});
      },
      deadline_ns);
  armed.resent = armed.resent || challenge.resent;
  return armed;
}

/// Why the firmware refused a command, from its CommandReply (docs/protocol.md).
std::string reply_reason(const CommandReply& r) {
  switch (r.outcome) {
    case CommandOutcome::kRefusedUnhealthy:
      return "a failsafe trigger is active (causes: " + causes_text(r.causes) +
             "): arming needs fresh sensors, a live simulator heartbeat and, with "
             "heartbeat.require_topside, the topside heartbeat";
    case CommandOutcome::kRefusedFailsafe:
      return "failsafe is latched (causes: " + causes_text(r.causes) + "); disarm first";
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

std::string refusal_hint(const std::string& name, const Telemetry& t) {
  if (!t.status.msg) {
    return "";
  }
  const VehicleMode m = t.status.msg->mode;
  if (m == VehicleMode::kFailsafe) {
    return "the vehicle is in failsafe (causes: " +
           (t.faults.msg ? causes_text(t.faults.msg->failsafe_reason) : std::string("?")) +
           "); disarm first, then clear the cause";
  }
  if (name == "arm") {
    return "the firmware arms only while no failsafe trigger is active: sensors fresh, simulator "
           "heartbeat alive and, with heartbeat.require_topside, the topside heartbeat";
  }
  if (name == "select") {
    return "a controller is selected only while disarmed";
  }
  if (name == "start" || name == "hold") {
    return name + " is accepted only while armed (arm first)";
  }
  return "";
}

int report_command(const Options& opt, const Console& c, const CommandRun& run, double elapsed_s) {
  const Telemetry& t = c.telemetry();
  std::string seen = "no ControllerStatus";
  if (t.status.msg) {
    seen = "mode " + mode_name(t.status.msg->mode) + ", controller " +
           controller_name(t.status.msg->controller);
  }
  std::string message;
  if (!run.outcome.ok) {
    if (!run.outcome.error.empty()) {
      message = run.name + ": " + run.outcome.error;
    } else if (g_stop != 0) {
      message =
          run.name + ": interrupted before the acknowledgement; ControllerStatus shows " + seen;
    } else {
      message = run.name + " refused or not acknowledged within " + json_number(opt.timeout_s) +
                " s: ControllerStatus shows " + seen + ", expected " + run.expected;
      const std::string reason = run.outcome.reply ? reply_reason(*run.outcome.reply) : "";
      const std::string hint = refusal_hint(run.name, t);
      if (run.outcome.reply && !reason.empty()) {  // (a reason implies the reply)
        message += "; auv-fw refused it: " + std::string(to_string(run.outcome.reply->outcome)) +
                   ", " + reason;
        if (run.outcome.reply->outcome == CommandOutcome::kRefusedWrongMode && !hint.empty()) {
          message += " (" + hint + ")";
        }
      } else if (!hint.empty()) {
        message += " (" + hint + ")";
      }
    }
    std::fprintf(stderr, "auv-topside: %s\n", message.c_str());
  }
  if (opt.json) {
    std::printf(
        "{\"command\":\"%s\",\"ok\":%s,\"resent\":%s,\"elapsed_s\":%s,\"mode\":%s,"
        "\"controller\":%s,\"expected\":\"%s\",\"error\":%s}\n",
        run.name.c_str(), run.outcome.ok ? "true" : "false", run.outcome.resent ? "true" : "false",
        json_number(elapsed_s).c_str(),
        t.status.msg ? ("\"" + mode_name(t.status.msg->mode) + "\"").c_str() : "null",
        t.status.msg ? ("\"" + controller_name(t.status.msg->controller) + "\"").c_str() : "null",
        run.expected.c_str(),
        run.outcome.ok ? "null" : ("\"" + json_escape(message) + "\"").c_str());
  } else if (run.outcome.ok) {
    std::printf("%s: acknowledged, %s (%.2f s%s)\n", run.name.c_str(), seen.c_str(), elapsed_s,
                run.outcome.resent ? ", sent twice" : "");
  }
  std::fflush(stdout);
  return static_cast<int>(run.outcome.ok ? Exit::kOk : Exit::kFailed);
}

int parse_controller(const std::string& text, ControllerId& out) {
  for (const ValueName& n : value_names(MessageKind::kCommand, "controller")) {
    if (text == n.name || text == std::to_string(n.raw)) {
      out = static_cast<ControllerId>(n.raw);
      return 0;
    }
  }
  return -1;
}

}  // namespace

// A function-try-block: an exception escaping the tool (std::bad_alloc, ...) exits 1 with a
// message, as auv::hal::parse_command_line() does for one escaping a subcommand (hal/cli.hpp).
int main(int argc, char** argv) try {
  CLI::App app{
      "auv-topside: operator console for auv-fw on a SocketCAN bus (arm, disarm, select, "
      "start, hold, status, watch). Exit: 0 ok, 1 refused / no acknowledgement / bus "
      "error, 2 bad usage."};
  app.require_subcommand(1);
  Options opt;
  std::string controller_text;
  int trajectory = 0;
  double watch_period_s = 0.5;
  std::uint64_t watch_count = 0;
  double watch_duration_s = 0.0;
  double status_listen_s = 1.2;
  bool watch_once = false;
  bool no_ansi = false;
  app.add_option("-i,--interface", opt.interface, "SocketCAN interface")->capture_default_str();
  app.add_option("-t,--timeout-s", opt.timeout_s,
                 "how long to wait for auv-fw's ControllerStatus acknowledgement")
      ->check(CLI::Range(0.01, 3600.0))
      ->capture_default_str();
  app.add_flag("--json", opt.json, "machine-readable output: one JSON object per line");
  std::string key_file;
  app.add_option("--key-file", key_file,
                 "authenticated mode: file holding auv-fw's [authority] mac_key (32 hex digits)");
  app.fallthrough();
  CLI::App* arm = app.add_subcommand("arm", "arm: wait for mode armed_hold");
  CLI::App* disarm = app.add_subcommand("disarm", "disarm: wait for mode disarmed");
  CLI::App* select = app.add_subcommand(
      "select",
      "select a controller (while disarmed): full_model, nominal_gsta, gsta_tde, pid, "
      "gsta_known_inertia, tdc");
  select->add_option("controller", controller_text, "controller name or id 0..5")->required();
  CLI::App* start = app.add_subcommand("start", "start the trajectory (armed): wait for tracking");
  start->add_option("--trajectory", trajectory, "trajectory id (auv-fw knows 0)")
      ->check(CLI::Range(0, 255))
      ->capture_default_str();
  CLI::App* hold = app.add_subcommand("hold", "hold the current pose (armed): wait for armed_hold");
  CLI::App* status = app.add_subcommand("status", "print one status snapshot and exit");
  status
      ->add_option("--listen-s", status_listen_s,
                   "listen this long before printing (heartbeats and LoopTiming are 1 Hz)")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  CLI::App* watch = app.add_subcommand("watch", "live status, refreshed in place (^C quits)");
  watch->add_option("--period-s", watch_period_s, "refresh period")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  watch->add_option("-n,--count", watch_count, "stop after this many refreshes (0 = until ^C)")
      ->check(CLI::NonNegativeNumber);
  watch->add_option("--duration-s", watch_duration_s, "stop after this long (0 = until ^C)")
      ->check(CLI::Range(0.0, 1e6));
  watch->add_flag("--once", watch_once, "one refresh, then exit (same as --count 1)");
  watch->add_flag("--no-ansi", no_ansi, "never redraw in place (default when not a terminal)");
  for (CLI::App* sub : {arm, disarm, select, start, hold, status, watch}) {
    sub->fallthrough();
  }
  if (const int rc = auv::hal::parse_command_line(app, argc, argv); rc != auv::hal::kContinue) {
    return rc;
  }
  if (!key_file.empty()) {
    std::FILE* f = std::fopen(key_file.c_str(), "r");
    std::string text;
    if (f != nullptr) {
      char buf[128];
      const std::size_t n = std::fread(buf, 1, sizeof(buf), f);
      std::fclose(f);
      text.assign(buf, n);
    }
    while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back())) != 0) {
      text.pop_back();
    }
    opt.key = auth::parse_key_hex(text);
    if (f == nullptr || !opt.key) {
      std::fprintf(stderr, "auv-topside: --key-file %s: %s\n", key_file.c_str(),
                   f == nullptr ? std::strerror(errno)
                                : "must hold 32 hex digits (a 128-bit key) and nothing else");
      return static_cast<int>(Exit::kUsage);
    }
  }
  ControllerId controller = 0;
  if (select->parsed() && parse_controller(controller_text, controller) != 0) {
    std::fprintf(stderr,
                 "auv-topside: unknown controller '%s' (full_model, nominal_gsta, gsta_tde, pid, "
                 "gsta_known_inertia, tdc or 0..5)\n",
                 controller_text.c_str());
    return static_cast<int>(Exit::kUsage);
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Console console(opt);
  std::string error;
  if (!console.open(error)) {
    std::fprintf(stderr, "auv-topside: CAN interface %s: %s\n", opt.interface.c_str(),
                 error.c_str());
    return static_cast<int>(Exit::kFailed);
  }
  const std::int64_t t0 = monotonic_ns();
  const std::int64_t deadline = t0 + static_cast<std::int64_t>(opt.timeout_s * 1e9);

  if (status->parsed() || watch->parsed()) {
    const bool ansi = watch->parsed() && !no_ansi && !opt.json && ::isatty(STDOUT_FILENO) != 0;
    const std::uint64_t count = status->parsed() ? 1 : (watch_once ? 1 : watch_count);
    const double period_s = status->parsed() ? status_listen_s : watch_period_s;
    const std::int64_t end_ns = watch->parsed() && watch_duration_s > 0.0
                                    ? t0 + static_cast<std::int64_t>(watch_duration_s * 1e9)
                                    : 0;
    if (!console.wait_first_status(deadline, error)) {
      std::fprintf(stderr, "auv-topside: %s\n", error.c_str());
      return static_cast<int>(Exit::kFailed);
    }
    std::uint64_t shown = 0;
    // The first snapshot waits for the 1 Hz messages (heartbeats, LoopTiming) too.
    std::int64_t next_ns =
        monotonic_ns() + static_cast<std::int64_t>(std::max(period_s, kFirstSnapshot_s) * 1e9);
    if (ansi) {
      std::fputs("\x1b[2J", stdout);
    }
    while (g_stop == 0 && (count == 0 || shown < count) &&
           (end_ns == 0 || monotonic_ns() < end_ns)) {
      if (!console.pump(20)) {
        std::fprintf(stderr, "auv-topside: %s\n", console.send_error().c_str());
        return static_cast<int>(Exit::kFailed);
      }
      if (monotonic_ns() < next_ns) {
        continue;
      }
      next_ns += static_cast<std::int64_t>(period_s * 1e9);
      ++shown;
      if (opt.json) {
        std::printf("%s\n", status_json(console).c_str());
      } else {
        const std::vector<std::string> lines = status_screen(console);
        if (ansi) {
          std::fputs("\x1b[H", stdout);
          for (const std::string& line : lines) {
            std::printf("%s\x1b[K\n", line.c_str());
          }
          std::fputs("\x1b[J", stdout);
        } else {
          if (shown > 1) {
            std::puts("");
          }
          for (const std::string& line : lines) {
            std::puts(line.c_str());
          }
        }
      }
      std::fflush(stdout);
    }
    return static_cast<int>(Exit::kOk);
  }

  if (!console.wait_first_status(deadline, error)) {
    std::fprintf(stderr, "auv-topside: %s\n", error.c_str());
    return static_cast<int>(Exit::kFailed);
  }
  if (opt.key && !console.wait_firmware_time(deadline)) {
    std::fprintf(stderr,
                 "auv-topside: no two consecutive TimeSync frames (0x011) from auv-fw on %s within "
                 "%s s: an authenticated command needs the firmware's time for its freshness\n",
                 opt.interface.c_str(), json_number(opt.timeout_s).c_str());
    return static_cast<int>(Exit::kFailed);
  }
  CommandRun run;
  Command cmd;
  if (arm->parsed()) {
    run.name = "arm";
    run.expected = "mode armed_hold";
    run.outcome = arm_sequence(console, deadline);
  } else if (disarm->parsed()) {
    run.name = "disarm";
    run.expected = "mode disarmed";
    cmd.command = CommandCode::kDisarm;
    run.outcome = console.command(
        cmd, [](const Telemetry& t) { return in_mode(t, {VehicleMode::kDisarmed}); }, deadline);
  } else if (select->parsed()) {
    run.name = "select";
    run.expected = "mode disarmed, controller " + controller_name(controller);
    cmd.command = CommandCode::kSelectController;
    cmd.controller = controller;
    run.outcome = console.command(
        cmd,
        [controller](const Telemetry& t) {
          return in_mode(t, {VehicleMode::kDisarmed}) && t.status.msg->controller == controller;
        },
        deadline);
  } else if (start->parsed()) {
    run.name = "start";
    run.expected = "mode tracking";
    cmd.command = CommandCode::kStartTrajectory;
    cmd.trajectory_id = static_cast<std::uint8_t>(trajectory);
    run.outcome = console.command(
        cmd, [](const Telemetry& t) { return in_mode(t, {VehicleMode::kTracking}); }, deadline);
  } else if (hold->parsed()) {
    run.name = "hold";
    run.expected = "mode armed_hold";
    cmd.command = CommandCode::kHold;
    run.outcome = console.command(
        cmd, [](const Telemetry& t) { return in_mode(t, {VehicleMode::kArmedHold}); }, deadline);
  }
  return report_command(opt, console, run, static_cast<double>(monotonic_ns() - t0) * 1e-9);
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-topside: internal error: %s\n", e.what());
  return auv::hal::kExitFailure;
} catch (...) {
  std::fputs("auv-topside: internal error: unknown exception\n", stderr);
  return auv::hal::kExitFailure;
}
