// The operator console's library (topside_console.hpp) on a VirtualBus against a scripted
// firmware that judges counters with the firmware's own LinkReceiver rules (window of 8, the
// duplicate-only Command link, the topside session start). Each console "process" is a new
// Console on its own bus node, as each auv-topside invocation is a new process.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <deque>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"
#include "auv/topside/console.hpp"

namespace {

using namespace auv::hal;
using namespace auv::proto;
using namespace auv::topside;

constexpr std::int64_t kMs = 1'000'000;

/// A firmware that speaks the protocol's command and telemetry rules, stepping every 50 ms.
class ScriptedFirmware {
 public:
  explicit ScriptedFirmware(VirtualBusNode& node) : node_(node) { restart(0); }

  /// Commands of these codes are dropped without a reply (a lost frame).
  std::set<CommandCode> ignore;
  /// The next command of this code is applied but its reply is not sent (a lost reply).
  std::optional<CommandCode> lose_reply_once;
  /// ControllerError.error_x sent each step (the codec clamps it to the wire's range).
  double error_x_m = 0.0;
  /// Also send a simulator heartbeat and depth samples while true.
  bool simulator_alive = true;
  /// Send nothing at all while true (no firmware on the bus).
  bool silent = false;

  /// Make the failsafe causes of `mask` (FailsafeCause bits) active from `now` on (an arm is
  /// refused while any is); FailsafeStatus carries them with their ages, one age a step.
  void set_active_causes(std::uint8_t mask, std::int64_t now) {
    for (std::size_t i = 0; i < since_ns_.size(); ++i) {
      const std::uint8_t b = bit(static_cast<FailsafeCause>(i));
      if ((mask & b) != 0 && (active_ & b) == 0) {
        since_ns_[i] = now;
      }
    }
    active_ = mask;
  }

  void restart(std::int64_t now) {
    rx_ = std::make_unique<LinkReceiver>(LinkReceiverConfig{8, true, true});
    tx_ = TxCounters{};
    mode_ = VehicleMode::kDisarmed;
    controller_ = 1;  // the configured default: nominal_gsta
    boot_ns_ = now;
    next_step_ns_ = now;
    next_hb_ns_ = now;
    step_ = 0;
    challenge_ = 0;
  }

  void tick(std::int64_t now) {
    RxFrame f;
    while (node_.receive(f)) {
      const AnyDecoded d = rx_->accept(f.frame, f.timestamp_ns);
      if (!d.ok()) {
        rejected_ids.push_back(f.frame.id);
        continue;
      }
      if (const auto* c = std::get_if<Command>(&d.msg)) {
        queued_.push_back(*c);
      }
    }
    if (now < next_step_ns_ || silent) {
      return;
    }
    next_step_ns_ += 50 * kMs;
    while (!queued_.empty()) {
      process(queued_.front());
      queued_.pop_front();
    }
    ControllerError err;
    err.error[0] = error_x_m;
    send(err);
    ControllerFaults faults;
    faults.rx_reject_count = static_cast<std::uint16_t>(rx_->rejected_total());
    send(faults);
    FailsafeStatus fs;
    fs.active_causes = active_;
    for (std::size_t k = 1; k <= since_ns_.size() && active_ != 0; ++k) {
      const std::size_t i = (age_turn_ + k) % since_ns_.size();
      if ((active_ & bit(static_cast<FailsafeCause>(i))) != 0) {
        age_turn_ = i;
        fs.age_cause = static_cast<FailsafeCause>(i);
        fs.age_s = static_cast<double>(now - since_ns_[i]) * 1e-9;
        break;
      }
    }
    send(fs);
    ControllerStatus st;
    st.mode = mode_;
    st.controller = controller_;
    st.step_index = step_++;
    send(st);
    if (simulator_alive) {
      PressureDepth p;
      p.valid = true;
      p.depth_m = 1.0;
      send(p);
    }
    if (now >= next_hb_ns_) {
      next_hb_ns_ += 1000 * kMs;
      Heartbeat hb;
      hb.node_id = static_cast<std::uint8_t>(NodeId::kFirmware);
      hb.state = NodeState::kOperational;
      hb.uptime_s = static_cast<std::uint32_t>((now - boot_ns_) / (1000 * kMs));
      send(hb);
      if (simulator_alive) {
        hb.node_id = static_cast<std::uint8_t>(NodeId::kSimulator);
        send(hb);
      }
    }
  }

  std::uint64_t rejected_total() const { return rx_->rejected_total(); }
  VehicleMode mode() const { return mode_; }
  std::uint8_t controller() const { return controller_; }
  std::vector<std::uint32_t> rejected_ids;

 private:
  template <typename M>
  void send(const M& m) {
    const Encoded e = tx_.encode(m);
    ASSERT_TRUE(e.status == EncodeStatus::kOk || e.status == EncodeStatus::kClamped);
    ASSERT_EQ(node_.send(e.frame), SendResult::kSent);
  }

  void process(const Command& c) {
    if (ignore.count(c.command) != 0) {
      return;
    }
    CommandReply r;
    r.command = c.command;
    const bool armed = mode_ == VehicleMode::kArmedHold || mode_ == VehicleMode::kTracking;
    switch (c.command) {
      case CommandCode::kArm:
        if (active_ != 0) {
          r.outcome = CommandOutcome::kRefusedUnhealthy;
          r.causes = active_ & 0x0FU;  // the reply's 4-bit field holds the first four causes
          break;
        }
        challenge_ = 0x123456;
        r.outcome = CommandOutcome::kChallenge;
        r.nonce = challenge_;
        r.validity_ms = 1000;
        break;
      case CommandCode::kArmConfirm:
        if (challenge_ == 0) {
          r.outcome = CommandOutcome::kNoChallenge;
        } else if (c.auth != challenge_) {
          r.outcome = CommandOutcome::kWrongNonce;
        } else {
          mode_ = VehicleMode::kArmedHold;
        }
        challenge_ = 0;
        break;
      case CommandCode::kDisarm:
        mode_ = VehicleMode::kDisarmed;
        challenge_ = 0;
        break;
      case CommandCode::kSelectController:
        if (mode_ != VehicleMode::kDisarmed) {
          r.outcome = CommandOutcome::kRefusedWrongMode;
        } else {
          controller_ = c.controller;
        }
        break;
      case CommandCode::kStartTrajectory:
        if (!armed) {
          r.outcome = CommandOutcome::kRefusedWrongMode;
        } else {
          mode_ = VehicleMode::kTracking;
        }
        break;
      case CommandCode::kHold:
        if (!armed) {
          r.outcome = CommandOutcome::kRefusedWrongMode;
        } else {
          mode_ = VehicleMode::kArmedHold;
        }
        break;
    }
    if (lose_reply_once == c.command) {
      lose_reply_once.reset();
      return;
    }
    send(r);
  }

  VirtualBusNode& node_;
  std::unique_ptr<LinkReceiver> rx_;
  TxCounters tx_;
  std::deque<Command> queued_;
  VehicleMode mode_ = VehicleMode::kDisarmed;
  std::uint8_t controller_ = 1;
  std::int64_t boot_ns_ = 0;
  std::int64_t next_step_ns_ = 0;
  std::int64_t next_hb_ns_ = 0;
  std::uint32_t step_ = 0;
  std::uint32_t challenge_ = 0;
  std::uint8_t active_ = 0;
  std::array<std::int64_t, kFailsafeCauseCount - 1> since_ns_{};  // every cause but none
  std::size_t age_turn_ = kFailsafeCauseCount - 2;
};

/// A bus with the scripted firmware, simulated time, and consoles on their own nodes. A
/// console's wait() advances time 1 ms at a time; background consoles (a `watch` kept open)
/// are pumped every millisecond.
class Bench {
 public:
  Bench() : bus_(VirtualBusConfig{16, 256, 4096, true}), fw_(*bus_.attach()) {}

  ConsoleIo io() {
    ConsoleIo io;
    io.bus = bus_.attach();
    io.now_ns = [this] { return now_; };
    io.wait = [this](int timeout_ms) { advance(std::min(timeout_ms, 2)); };
    io.interface = "vbus";
    return io;
  }
  /// A console pumped in the background (its wait() never advances time itself).
  Console& background() {
    ConsoleIo bg = io();
    bg.wait = [](int) {};
    background_.push_back(std::make_unique<Console>(bg, ConsoleOptions{}));
    return *background_.back();
  }
  /// Another console on its own node whose heartbeat comes every `period_ms` (a late one).
  void late_topside(int period_ms) {
    late_node_ = bus_.attach();
    late_period_ms_ = period_ms;
  }
  void advance(int ms) {
    for (int i = 0; i < std::max(ms, 1); ++i) {
      now_ += kMs;
      bus_.set_time_ns(now_);
      if (late_node_ != nullptr && now_ % (late_period_ms_ * kMs) == 0) {
        Heartbeat hb;
        hb.node_id = static_cast<std::uint8_t>(NodeId::kTopside);
        hb.state = NodeState::kOperational;
        ASSERT_EQ(late_node_->send(late_tx_.encode(hb).frame), SendResult::kSent);
      }
      fw_.tick(now_);
      for (auto& c : background_) {
        (void)c->pump(0);
      }
    }
  }
  /// One auv-topside process: a new Console that runs one command to its end.
  CommandRun run(const CommandRequest& req, double timeout_s = 2.0) {
    Console c(io(), ConsoleOptions{timeout_s, std::nullopt});
    std::string error;
    EXPECT_TRUE(c.wait_first_status(now_ + 2000 * kMs, error)) << error;
    last_heartbeats_sent = 0;
    CommandRun r = run_command(c, req, now_);
    last_heartbeats_sent = c.heartbeats_sent();
    last_report = report_command(c, r, false);
    return r;
  }
  ScriptedFirmware& fw() { return fw_; }
  std::int64_t now() const { return now_; }
  std::uint64_t last_heartbeats_sent = 0;
  CommandReport last_report;

 private:
  VirtualBus bus_;
  ScriptedFirmware fw_;
  std::int64_t now_ = 0;
  std::vector<std::unique_ptr<Console>> background_;
  VirtualBusNode* late_node_ = nullptr;
  int late_period_ms_ = 1000;
  TxCounters late_tx_;
};

CommandRequest req(CommandName n, ControllerId controller = 0) {
  CommandRequest r;
  r.name = n;
  r.controller = controller;
  return r;
}

void run_session(Bench& b) {
  for (const CommandRequest& r :
       {req(CommandName::kSelect, 2), req(CommandName::kArm), req(CommandName::kStart),
        req(CommandName::kHold), req(CommandName::kStart), req(CommandName::kHold),
        req(CommandName::kDisarm), req(CommandName::kSelect, 1), req(CommandName::kArm),
        req(CommandName::kDisarm)}) {
    const CommandRun run = b.run(r);
    EXPECT_TRUE(run.outcome.ok) << run.name << ": " << b.last_report.stderr_text;
    EXPECT_FALSE(run.outcome.resent) << run.name << " needed a resend";
    b.advance(100);
  }
}

// The bench procedure with a `watch` console kept open: every command of every new console
// process succeeds first time and the firmware refuses no frame, heartbeats included.
TEST(TopsideConsole, CleanSessionWithWatchConsoleHasNoRefusedFrame) {
  Bench b;
  Console& watch = b.background();
  b.advance(3000);
  ASSERT_TRUE(watch.sending_heartbeat());
  run_session(b);
  b.advance(3000);
  EXPECT_EQ(b.fw().rejected_total(), 0U);
  EXPECT_TRUE(b.fw().rejected_ids.empty())
      << "first refused id 0x" << std::hex << b.fw().rejected_ids.front();
  EXPECT_EQ(b.fw().mode(), VehicleMode::kDisarmed);
  EXPECT_EQ(b.fw().controller(), 1U);
}

// The same with no watch console: each command console is the topside node while it runs
// (an arm console sends the heartbeat after its listen), still nothing refused.
TEST(TopsideConsole, CleanSessionOfCommandConsolesAloneHasNoRefusedFrame) {
  Bench b;
  b.advance(500);
  run_session(b);
  EXPECT_EQ(b.fw().rejected_total(), 0U);
}

// A command console started while a watch console sends the heartbeat listens first, hears it
// and sends none of its own: the watch console's heartbeat sequence is never broken.
TEST(TopsideConsole, CommandConsoleLeavesTheWatchConsolesHeartbeatAlone) {
  Bench b;
  Console& watch = b.background();
  b.advance(2500);
  const std::uint64_t before = watch.heartbeats_sent();
  const CommandRun arm = b.run(req(CommandName::kArm));
  EXPECT_TRUE(arm.outcome.ok) << b.last_report.stderr_text;
  EXPECT_EQ(b.last_heartbeats_sent, 0U);
  b.advance(2000);
  EXPECT_GT(watch.heartbeats_sent(), before);
  EXPECT_TRUE(watch.sending_heartbeat());
  EXPECT_EQ(b.fw().rejected_total(), 0U);
}

// A console that is only late (heartbeats 1.8 s apart, as a loaded guest delivers them) is not
// joined by a second sender: a console running 6 s beside it sends no heartbeat, and the
// firmware refuses nothing (a second sender would repeat the late console's next counter).
TEST(TopsideConsole, LateWatchConsoleIsNotJoinedByASecondHeartbeat) {
  Bench b;
  b.late_topside(1800);
  b.advance(4000);
  Console c(b.io(), ConsoleOptions{});
  while (b.now() < c.start_ns() + 6000 * kMs) {
    ASSERT_TRUE(c.pump(20));
  }
  EXPECT_EQ(c.heartbeats_sent(), 0U);
  EXPECT_TRUE(c.foreign_heartbeat());
  EXPECT_EQ(b.fw().rejected_total(), 0U);
}

// A command the firmware never answers is not reported done because ControllerStatus already
// shows the state it asks for (select of the controller already selected).
TEST(TopsideConsole, ResultIsTheCommandReplyNeverTheStatus) {
  Bench b;
  b.advance(500);
  b.fw().ignore.insert(CommandCode::kSelectController);
  const CommandRun run = b.run(req(CommandName::kSelect, 1));  // already nominal_gsta
  EXPECT_FALSE(run.outcome.ok);
  EXPECT_TRUE(run.outcome.resent);
  EXPECT_FALSE(run.outcome.reply.has_value());
  EXPECT_NE(b.last_report.stderr_text.find("not answered: no CommandReply"), std::string::npos)
      << b.last_report.stderr_text;
  EXPECT_EQ(b.last_report.exit_code, 1);
}

// A refusal is reported with the firmware's outcome and the reason.
TEST(TopsideConsole, RefusalCarriesTheFirmwaresOutcome) {
  Bench b;
  b.advance(500);
  const CommandRun run = b.run(req(CommandName::kStart));
  EXPECT_FALSE(run.outcome.ok);
  ASSERT_TRUE(run.outcome.reply.has_value());
  EXPECT_EQ(run.outcome.reply->outcome, CommandOutcome::kRefusedWrongMode);
  EXPECT_FALSE(run.outcome.resent);
  EXPECT_NE(b.last_report.stderr_text.find("start refused by auv-fw: refused_wrong_mode"),
            std::string::npos)
      << b.last_report.stderr_text;
  EXPECT_NE(b.last_report.stderr_text.find("only while armed"), std::string::npos);
}

// The arm confirm was applied but its reply lost: the resend's no_challenge, with the vehicle
// armed, is the first confirm's success, not a failure.
TEST(TopsideConsole, ArmConfirmResendAnsweredNoChallengeWhileArmedIsAccepted) {
  Bench b;
  b.advance(500);
  b.fw().lose_reply_once = CommandCode::kArmConfirm;
  const CommandRun run = b.run(req(CommandName::kArm));
  EXPECT_TRUE(run.outcome.ok) << b.last_report.stderr_text;
  EXPECT_TRUE(run.outcome.resent);
  EXPECT_TRUE(run.outcome.applied_before_resend);
  ASSERT_TRUE(run.outcome.reply.has_value());
  EXPECT_EQ(run.outcome.reply->outcome, CommandOutcome::kNoChallenge);
  EXPECT_EQ(b.fw().mode(), VehicleMode::kArmedHold);
  EXPECT_NE(b.last_report.stdout_text.find("applied by the first frame"), std::string::npos);
}

// A watch console notices a firmware restart and says the earlier selection is lost.
TEST(TopsideConsole, FirmwareRestartIsNoticedWithTheLostSelection) {
  Bench b;
  Console& watch = b.background();
  b.advance(2000);
  ASSERT_TRUE(b.run(req(CommandName::kSelect, 2)).outcome.ok);
  b.advance(3000);
  EXPECT_TRUE(watch.firmware_restarts().empty());
  b.fw().restart(b.now());
  b.advance(3000);
  ASSERT_EQ(watch.firmware_restarts().size(), 1U);
  std::string screen;
  for (const std::string& line : status_screen(watch, "00:00:00")) {
    screen += line + "\n";
  }
  EXPECT_NE(screen.find("NOTICE      auv-fw restarted"), std::string::npos) << screen;
  EXPECT_NE(screen.find("the selection gsta_tde made before is lost: select it again"),
            std::string::npos)
      << screen;
  EXPECT_NE(status_json(watch).find("\"firmware_restarts\":1"), std::string::npos);
}

// A node and a sensor that fell silent show STALE with their age, not "ok (80 s)".
TEST(TopsideConsole, SilentNodeAndSensorAreShownStaleWithTheirAge) {
  Bench b;
  Console& watch = b.background();
  b.advance(2000);
  b.fw().simulator_alive = false;
  b.advance(80'000);
  std::string screen;
  for (const std::string& line : status_screen(watch, "00:00:00")) {
    screen += line + "\n";
  }
  EXPECT_NE(screen.find("simulator STALE 80 s (last operational/ok)"), std::string::npos) << screen;
  EXPECT_NE(screen.find("depth STALE 80 s"), std::string::npos) << screen;
  EXPECT_NE(screen.find("firmware operational/ok"), std::string::npos) << screen;
  const std::string j = status_json(watch);
  EXPECT_NE(j.find("\"simulator\":{\"state\":\"operational\",\"health\":\"ok\""),
            std::string::npos);
  EXPECT_NE(j.find("\"stale\":true"), std::string::npos);
}

// An error past the wire's range (int13 at 1 mm: -4.096 m) is marked as clipped.
TEST(TopsideConsole, ValuesAtTheWireLimitAreMarkedClipped) {
  Bench b;
  Console& watch = b.background();
  b.fw().error_x_m = -8.0;
  b.advance(2000);
  std::string screen;
  for (const std::string& line : status_screen(watch, "00:00:00")) {
    screen += line + "\n";
  }
  EXPECT_NE(screen.find("-4.096*"), std::string::npos) << screen;
  EXPECT_NE(screen.find("* at the wire's range limit"), std::string::npos);
  EXPECT_NE(status_json(watch).find("\"clipped\":[\"error_x\"]"), std::string::npos);
  b.fw().error_x_m = 1.0;
  b.advance(200);
  EXPECT_NE(status_json(watch).find("\"clipped\":[]"), std::string::npos);
}

// watch lists the ACTIVE failsafe causes with their ages while disarmed (nothing latched), each
// cause by its own name, also those beyond the 4-bit fields (time); a refused arm names them all.
TEST(TopsideConsole, WatchListsTheActiveCausesWithTheirAges) {
  Bench b;
  Console& watch = b.background();
  b.advance(1000);
  b.fw().set_active_causes(bit(FailsafeCause::kSensor), b.now());
  b.advance(3000);
  b.fw().set_active_causes(bit(FailsafeCause::kSensor) | bit(FailsafeCause::kTime), b.now());
  b.advance(2000);
  const std::vector<ActiveCause> a = active_causes(watch.telemetry(), watch.now());
  ASSERT_EQ(a.size(), 2U);
  EXPECT_EQ(a[0].name, "sensor");
  EXPECT_NEAR(a[0].age_s, 5.0, 0.06);
  EXPECT_EQ(a[1].name, "time");
  EXPECT_NEAR(a[1].age_s, 2.0, 0.06);
  std::string screen;
  for (const std::string& line : status_screen(watch, "00:00:00")) {
    screen += line + "\n";
  }
  EXPECT_NE(screen.find("failsafe    active causes sensor 5.0 s, time 2.0 s   latched none"),
            std::string::npos)
      << screen;
  const std::string j = status_json(watch);
  EXPECT_NE(j.find("\"active_causes\":[{\"cause\":\"sensor\",\"age_s\":5"), std::string::npos) << j;
  EXPECT_NE(j.find("{\"cause\":\"time\",\"age_s\":2"), std::string::npos) << j;
  EXPECT_NE(j.find("\"latched_causes\":\"none\""), std::string::npos) << j;

  const CommandRun arm = b.run(req(CommandName::kArm));
  EXPECT_FALSE(arm.outcome.ok);
  EXPECT_NE(b.last_report.stderr_text.find("a failsafe trigger is active (causes: sensor,time)"),
            std::string::npos)
      << b.last_report.stderr_text;

  // Cleared, then active again: a new age, not the old one continued.
  b.fw().set_active_causes(0, b.now());
  b.advance(200);
  EXPECT_TRUE(active_causes(watch.telemetry(), watch.now()).empty());
  b.fw().set_active_causes(bit(FailsafeCause::kSensor), b.now());
  b.advance(1000);
  const std::vector<ActiveCause> again = active_causes(watch.telemetry(), watch.now());
  ASSERT_EQ(again.size(), 1U);
  EXPECT_NEAR(again[0].age_s, 1.0, 0.06);
}

/// Everything written to a temporary FILE*.
std::string contents(std::FILE* f) {
  std::fflush(f);
  if (std::fseek(f, 0, SEEK_SET) != 0) {
    return {};
  }
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof(buf), f)) > 0;) {
    out.append(buf, n);
  }
  return out;
}

// `watch --json --count 3`: three JSON snapshots, the first after the 1 Hz messages (1.1 s),
// then one a period; `status`: one screen, with the clock given.
TEST(TopsideConsole, RunViewPrintsCountSnapshotsAPeriodApart) {
  Bench b;
  b.advance(500);
  Console c(b.io(), ConsoleOptions{});
  std::FILE* out = std::tmpfile();
  std::FILE* err = std::tmpfile();
  ViewOptions v;
  v.json = true;
  v.count = 3;
  v.period_s = 0.5;
  const std::int64_t t0 = b.now();
  EXPECT_EQ(run_view(
                c, v, [] { return "12:00:00"; }, out, err),
            0);
  const std::string text = contents(out);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3) << text;
  EXPECT_NE(text.find("\"mode\":\"disarmed\""), std::string::npos);
  // After the first ControllerStatus (up to one 50 ms firmware step): 1.1 s, then two periods.
  const double elapsed_s = static_cast<double>(b.now() - t0) * 1e-9;
  EXPECT_GE(elapsed_s, 1.1 + 2 * 0.5);
  EXPECT_LE(elapsed_s, 1.1 + 2 * 0.5 + 0.06);
  EXPECT_TRUE(contents(err).empty());

  Console s(b.io(), ConsoleOptions{});
  std::FILE* screen = std::tmpfile();
  EXPECT_EQ(run_view(
                s, ViewOptions{false, false, 1, 0.2, 0.0}, [] { return "12:00:00"; }, screen, err),
            0);
  EXPECT_EQ(contents(screen).rfind("auv-topside  vbus  12:00:00\nmode        disarmed", 0), 0U)
      << contents(screen);
  std::fclose(out);
  std::fclose(err);
  std::fclose(screen);
}

// No ControllerStatus within the timeout: exit 1 with the reason on stderr, nothing on stdout.
TEST(TopsideConsole, RunViewWithoutFirmwareFailsWithAMessage) {
  Bench b;
  b.fw().silent = true;
  Console c(b.io(), ConsoleOptions{0.5, std::nullopt});
  std::FILE* out = std::tmpfile();
  std::FILE* err = std::tmpfile();
  EXPECT_EQ(run_view(
                c, ViewOptions{}, [] { return ""; }, out, err),
            1);
  EXPECT_TRUE(contents(out).empty());
  EXPECT_NE(contents(err).find("auv-topside: "), std::string::npos);
  std::fclose(out);
  std::fclose(err);
}

// A command through run_operator_command: the report's line on stdout and exit 0; a refusal on
// stderr and exit 1.
TEST(TopsideConsole, RunOperatorCommandReportsAndExits) {
  Bench b;
  b.advance(500);
  std::FILE* out = std::tmpfile();
  std::FILE* err = std::tmpfile();
  Console c(b.io(), ConsoleOptions{});
  EXPECT_EQ(run_operator_command(c, req(CommandName::kSelect, 2), false, out, err), 0);
  EXPECT_EQ(
      contents(out).rfind("select: accepted by auv-fw, mode disarmed, controller gsta_tde", 0), 0U)
      << contents(out);
  Console d(b.io(), ConsoleOptions{});
  EXPECT_EQ(run_operator_command(d, req(CommandName::kStart), true, out, err), 1);
  EXPECT_NE(contents(err).find("start refused by auv-fw: refused_wrong_mode"), std::string::npos);
  EXPECT_NE(contents(out).find("{\"command\":\"start\",\"ok\":false"), std::string::npos);
  EXPECT_EQ(b.fw().rejected_total(), 0U);
  std::fclose(out);
  std::fclose(err);
}

// --key-file: 32 hex digits and a newline are a key; a short key and a missing file are refused
// with the file's name.
TEST(TopsideConsole, KeyFileHoldsExactly32HexDigits) {
  const std::string path = ::testing::TempDir() + "topside_key_" + std::to_string(::getpid());
  std::string error;
  for (const auto& [text, ok] :
       {std::pair<std::string, bool>{"00112233445566778899aabbccddeeff\n", true},
        {"0011223344556677", false},
        {"00112233445566778899aabbccddeeff extra", false}}) {
    {
      std::ofstream key(path, std::ios::trunc);
      ASSERT_TRUE(key.good()) << path;
      key << text;
    }
    error.clear();
    EXPECT_EQ(read_key_file(path, error).has_value(), ok) << text;
    EXPECT_EQ(error.empty(), ok) << error;
  }
  EXPECT_NE(error.find(path), std::string::npos);
  std::remove(path.c_str());
  EXPECT_FALSE(read_key_file(path, error).has_value());
  EXPECT_NE(error.find("No such file"), std::string::npos) << error;
}

}  // namespace
