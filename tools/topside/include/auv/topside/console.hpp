// The operator console's logic (auv-topside), independent of the OS: a Console speaks to auv-fw
// through any CanBus and reads time and waits through ConsoleIo, so the same code runs on
// SocketCAN (tools/topside/auv_topside.cpp) and on a VirtualBus against a scripted firmware in the
// unit tests (tests/tools/topside_console_test.cpp). A host tool library, not real-time code: it
// allocates (strings) and may block in ConsoleIo::wait.
//
// Contracts (docs/hal.md, "auv-topside"):
//   - Listen first. A console sends no frame before it has listened: no Command during the first
//     kCommandListen_ns (0.3 s), no topside heartbeat during the first kHeartbeatListen_ns (2 s).
//     The firmware
//     starts a new sequence on a topside ID after a silence (hal/link_receiver.hpp,
//     topside_session_gap_ns: 250 ms on Command, 1.2 s on the heartbeat), so a console that
//     listened longer than that is never refused for its counter; one that heard another
//     console's frames on an ID continues that sequence (counter + 1).
//   - One topside heartbeat on the bus: a console sends HeartbeatTopside (0x702) every second only
//     while no other console's has been heard for kForeignHeartbeatHold_ns (a `watch` kept open
//     is the heartbeat; short command consoles then send none).
//   - Every command's result is the firmware's CommandReply to it (docs/protocol.md,
//     "Commands"): accepted, challenge, or a refusal with its reason; never inferred from
//     ControllerStatus. A command without a reply after kResendAfterStatusFrames statuses is
//     sent once more with the next counter; an arm confirm whose resend is answered
//     `no_challenge` while ControllerStatus shows the vehicle armed was applied by the first
//     frame (its reply was lost) and counts as accepted.
//   - A firmware restart (its heartbeat's uptime drops) is noticed: auv-fw comes back disarmed
//     with its configured controller, so a `select` made before is lost; the console says so.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "auv/hal/can_bus.hpp"
#include "auv/hal/time.hpp"
#include "auv/protocol/authority.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"

namespace auv::topside {

namespace auth = proto::auth;
using hal::BusStats;
using hal::CanBus;
using hal::kNsPerMs;
using hal::kNsPerS;
using hal::RxFrame;
using hal::SendResult;
using proto::CanFrame;

/// The topside heartbeat period (the protocol's cycle time for 0x702).
inline constexpr std::int64_t kHeartbeatPeriod_ns = 1000 * kNsPerMs;
/// Another topside's heartbeat heard within this long keeps ours silent: 2.2 periods, so a
/// console that is only late (a loaded, emulated host: a second sender joined a late `watch` in
/// the vcan guest with the former 1.5 s and repeated its counter) is not joined by a second
/// sender, and still under the shipped topside_timeout_ms (2.5 s), so a console that takes over
/// from a closed `watch` does it before the firmware's heartbeat failsafe.
inline constexpr std::int64_t kForeignHeartbeatHold_ns = 2200 * kNsPerMs;
/// Listening before the first heartbeat: two periods, longer than the firmware's session gap on
/// 0x702 (1.2 s), so a running console (even a late one) is heard before we would interleave.
inline constexpr std::int64_t kHeartbeatListen_ns = 2000 * kNsPerMs;
/// Listening before the first Command: longer than the firmware's session gap on 0x020 (250 ms).
inline constexpr std::int64_t kCommandListen_ns = 300 * kNsPerMs;
/// ControllerStatus frames after a send without a CommandReply before the one resend.
inline constexpr int kResendAfterStatusFrames = 4;
/// A node whose heartbeat is older than this many periods is shown stale.
inline constexpr double kStaleHeartbeatPeriods = 3.0;
/// A sensor message older than max(kStaleSensorPeriods x its DBC cycle, kStaleSensorMin_ms).
inline constexpr double kStaleSensorPeriods = 3.0;
inline constexpr double kStaleSensorMin_ms = 1000.0;

/// How a Console reads time and waits (the OS, or a test's simulated firmware).
struct ConsoleIo {
  CanBus* bus = nullptr;
  /// Monotonic time, ns.
  std::function<std::int64_t()> now_ns;
  /// Block up to timeout_ms until a frame may be readable (SocketCAN: poll). A test advances its
  /// simulated clock and runs its scripted firmware here.
  std::function<void(int timeout_ms)> wait;
  /// True once the operator asked to stop (SIGINT, SIGTERM).
  std::function<bool()> stop_requested = [] { return false; };
  std::string interface = "can0";
};

struct ConsoleOptions {
  double timeout_s = 2.0;  ///< how long a command waits for its CommandReply
  /// Authenticated mode: every Command is sealed with a MAC and a freshness value.
  std::optional<auth::Key> key;
};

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
  Latest<proto::ControllerStatus> status;
  Latest<proto::ControllerSigma> sigma;
  Latest<proto::ControllerError> error;
  Latest<proto::ControllerFaults> faults;
  Latest<proto::LoopTiming> timing;
  std::array<Latest<proto::ThrusterSetpoints>, proto::kSetpointGroups> setpoints;
  std::array<Latest<proto::ThrusterTelemetry>, proto::kThrusterCount> thrusters;
  std::array<Latest<proto::Heartbeat>, proto::kNodeCount> heartbeats;
  Latest<proto::Ahrs> ahrs;
  Latest<proto::AhrsMotion> ahrs_motion;
  Latest<proto::PressureDepth> depth;
  Latest<proto::DvlVelocity> dvl;
  Latest<proto::PositionFix> position;
  Latest<proto::CommandReply> reply;  ///< the firmware's answer to the latest Command it processed
  Latest<proto::FailsafeStatus> failsafe;
  /// Per FailsafeCause value: the age the latest FailsafeStatus carried for it and when; reset
  /// by a FailsafeStatus in which the cause is not active (a new activation has a new age).
  std::array<Latest<double>, proto::kFailsafeCauseCount> cause_age_s;
};

/// One active failsafe cause as the console shows it.
struct ActiveCause {
  std::string name;  ///< the DBC's FailsafeCause name
  /// How long it has been active: the firmware's age plus the time since that frame; NaN until
  /// a FailsafeStatus carried this cause's age (one age per frame, in turn).
  double age_s = 0.0;
};
/// The active failsafe causes (FailsafeStatus.active) in value order, with their ages at now_ns.
std::vector<ActiveCause> active_causes(const Telemetry& t, std::int64_t now_ns);
/// "sensor 12.3 s, time 0.4 s" ("none"; "?" for an age not received yet).
std::string active_causes_text(const std::vector<ActiveCause>& causes);

/// A firmware restart seen by this console (the firmware heartbeat's uptime dropped).
struct FirmwareRestart {
  std::int64_t time_ns = 0;  ///< when the console noticed it
  std::uint32_t uptime_before_s = 0;
  std::uint32_t uptime_after_s = 0;
  /// The controller ControllerStatus showed before the restart (a selection auv-fw forgot when
  /// it differs from the one after).
  std::optional<proto::ControllerId> controller_before;
};

class Console {
 public:
  Console(ConsoleIo io, ConsoleOptions options);

  /// Receive for up to `budget_ms` (earlier once something arrived), sending the heartbeat when
  /// due. false on a bus error that stops the tool (send_error()).
  bool pump(int budget_ms);

  /// Pump until a ControllerStatus arrived after `after_ns` satisfies `pred(telemetry)`, or the
  /// deadline passes (false; also false on a bus error or a stop request).
  bool wait_for(std::int64_t deadline_ns, std::int64_t after_ns,
                const std::function<bool(const Telemetry&)>& pred);
  /// Waits for the first ControllerStatus; false (with a message) when none comes in time.
  bool wait_first_status(std::int64_t deadline_ns, std::string& error);
  /// Authenticated mode: pump until two consecutive TimeSyncs gave the firmware's time.
  bool wait_firmware_time(std::int64_t deadline_ns);

  struct Outcome {
    bool ok = false;
    bool resent = false;
    /// The resend of an arm confirm was answered no_challenge while the vehicle showed armed:
    /// the first frame had been applied.
    bool applied_before_resend = false;
    std::string error;  ///< bus error; empty when the reply just did not come
    /// The firmware's CommandReply to this command (the last one, after a resend).
    std::optional<proto::CommandReply> reply;
  };

  /// Send one command and wait for the firmware's CommandReply to it (see the header comment).
  /// Waits out kCommandListen_ns since the console started before the first send.
  Outcome command(const proto::Command& cmd, std::int64_t deadline_ns);

  /// Send one Command frame through the codec; false with a message on a bus error. With a key,
  /// the frame is sealed (docs/protocol.md, "Authenticated mode").
  bool send(const proto::Command& plain, std::string& error);

  const Telemetry& telemetry() const { return tel_; }
  const proto::LinkReceiver& receiver() const { return rx_; }
  BusStats stats() const { return io_.bus->stats(); }
  /// This console sends the topside heartbeat now (listened, and no other console's heard).
  bool sending_heartbeat() const;
  /// Another console's heartbeat has been heard within kForeignHeartbeatHold_ns.
  bool foreign_heartbeat() const { return foreign_topside(now()); }
  std::uint64_t heartbeats_sent() const { return heartbeats_sent_; }
  std::uint64_t commands_sent() const { return commands_sent_; }
  const std::string& interface() const { return io_.interface; }
  std::int64_t start_ns() const { return start_ns_; }
  std::int64_t now() const { return io_.now_ns(); }
  bool stop_requested() const { return io_.stop_requested(); }
  const std::string& send_error() const { return send_error_; }
  const ConsoleOptions& options() const { return opt_; }
  /// Firmware restarts seen since the console started (oldest first).
  const std::vector<FirmwareRestart>& firmware_restarts() const { return restarts_; }

 private:
  bool foreign_topside(std::int64_t now_ns) const;
  /// command()'s wait before its first send: pumps until kCommandListen_ns since the start.
  /// false on a stop request or a bus error (out.error set).
  bool listen_before_commands(Outcome& out);
  /// command()'s look at the CommandReplies that arrived since `replies_seen` (oldest first;
  /// advanced to the current count): the first one to `cmd` received after `sent_ns` settles
  /// the outcome (true; out.reply set, out.ok for accepted or challenge, and for a resent arm
  /// confirm answered no_challenge whether the vehicle shows armed). false when none did.
  bool settled_by_reply(const proto::Command& cmd, std::int64_t sent_ns,
                        std::uint64_t& replies_seen, std::int64_t deadline_ns, Outcome& out);
  void maybe_heartbeat();
  bool send_frame(const CanFrame& frame);
  void handle(const CanFrame& frame, std::int64_t now);
  /// Continue another console's counters on the topside IDs (Command, 0x702).
  void follow_counters(const proto::AnyDecoded& d, std::int64_t now);
  void on_heartbeat(const proto::Heartbeat& hb, std::int64_t now);
  void on_failsafe_status(const proto::FailsafeStatus& fs, std::int64_t now);
  void on_time_sync(const proto::TimeSync& ts, std::int64_t now);

  ConsoleIo io_;
  ConsoleOptions opt_;
  proto::LinkReceiver rx_;
  proto::TxCounters tx_;
  Telemetry tel_;
  std::int64_t start_ns_ = 0;
  std::int64_t last_hb_ns_ = 0;
  std::int64_t foreign_hb_ns_ = 0;  ///< last heartbeat heard on 0x702 from another console
  bool foreign_hb_seen_ = false;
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
  std::vector<FirmwareRestart> restarts_;
  /// The controller ControllerStatus showed at the firmware's previous heartbeat.
  std::optional<proto::ControllerId> fw_controller_;
  /// Recent CommandReplies with their reception time (command() reads each one it missed).
  std::vector<std::pair<proto::CommandReply, std::int64_t>> reply_log_;
};

// ---------------------------------------------------------------------------------------------
// Operator commands
// ---------------------------------------------------------------------------------------------

enum class CommandName : std::uint8_t { kArm, kDisarm, kSelect, kStart, kHold };

struct CommandRequest {
  CommandName name = CommandName::kHold;
  proto::ControllerId controller = 0;  ///< select
  std::uint8_t trajectory = 0;         ///< start
};

struct CommandRun {
  std::string name;      ///< as typed: arm, disarm, select, start, hold
  std::string expected;  ///< the state it asks for, for messages
  Console::Outcome outcome;
  double elapsed_s = 0.0;
};

/// Run one operator command to its CommandReply (arm: request, challenge, confirm), then wait
/// for the ControllerStatus after the reply so the report shows the mode it led to. Each wait is
/// options().timeout_s long from when the console may send (after its listen); `deadline_ns`
/// only extends it.
CommandRun run_command(Console& c, const CommandRequest& req, std::int64_t deadline_ns);

/// The one-line report of a command: stderr text (empty when ok) and stdout text (a JSON object
/// with --json, else the "NAME: accepted ..." line when ok).
struct CommandReport {
  std::string stderr_text;
  std::string stdout_text;
  int exit_code = 1;  ///< 0 accepted, 1 refused / no reply / bus error
};
CommandReport report_command(const Console& c, const CommandRun& run, bool json);

/// Why the firmware refused a command, from its CommandReply. `every_cause`: the full cause mask
/// (FailsafeStatus: active for refused_unhealthy, latched for refused_failsafe) when known;
/// otherwise the reply's four cause bits are shown.
std::string reply_reason(const proto::CommandReply& r,
                         std::optional<std::uint8_t> every_cause = std::nullopt);
/// "topside_heartbeat,sensor" for a FailsafeCause mask (bit i: the cause of value i, the DBC's
/// names); "none" for 0.
std::string causes_text(std::uint8_t mask);
std::string mode_name(proto::VehicleMode m);
std::string controller_name(proto::ControllerId c);
/// Parse a controller name or id 0..5; false when unknown.
bool parse_controller(const std::string& text, proto::ControllerId& out);

// ---------------------------------------------------------------------------------------------
// Status: one snapshot as JSON or as a screen of text
// ---------------------------------------------------------------------------------------------

/// One JSON object (status --json, watch --json).
std::string status_json(const Console& c);
/// The watch screen, one string per line; `clock` is the wall-clock text of its first line.
std::vector<std::string> status_screen(const Console& c, const std::string& clock);

// ---------------------------------------------------------------------------------------------
// The command line's actions (auv-topside's main() parses the options and calls these)
// ---------------------------------------------------------------------------------------------

/// auv-fw's [authority] mac_key from a file: 32 hex digits, trailing whitespace allowed.
/// nullopt with a message naming the file when it cannot be read or holds anything else.
std::optional<auth::Key> read_key_file(const std::string& path, std::string& error);

/// How `status` (one snapshot) and `watch` (a snapshot every period) show the vehicle.
struct ViewOptions {
  bool json = false;        ///< one JSON object per snapshot and line (status_json)
  bool ansi = false;        ///< redraw the screen in place (a terminal)
  std::uint64_t count = 0;  ///< stop after this many snapshots; 0: until stopped or duration_s
  double period_s = 0.5;    ///< between snapshots; the first waits at least kFirstSnapshot_s
  double duration_s = 0.0;  ///< stop after this long since the console started; 0: no limit
};
/// The first snapshot waits for the 1 Hz messages (heartbeats, LoopTiming) too.
inline constexpr double kFirstSnapshot_s = 1.1;

/// Waits for the first ControllerStatus (options().timeout_s), then prints snapshots on `out`
/// (status_json or status_screen with `clock()` as its time) until count, duration or a stop
/// request. Returns the exit code: 0; 1 with a message on `err` when no ControllerStatus came or
/// the bus failed.
int run_view(Console& c, const ViewOptions& view, const std::function<std::string()>& clock,
             std::FILE* out, std::FILE* err);

/// One operator command to its end: waits for the first ControllerStatus (and, authenticated,
/// for the firmware's time), runs it (run_command) and prints its report (report_command) on
/// `out` and `err`. Returns the exit code (0 accepted, 1 refused / no reply / bus error).
int run_operator_command(Console& c, const CommandRequest& req, bool json, std::FILE* out,
                         std::FILE* err);

}  // namespace auv::topside
