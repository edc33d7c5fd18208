// The simulator's CAN node as the firmware sees it: sensor rates and latency, ESC behaviour.
#include "auv/sim/can_node/sim_can_node.hpp"

#include <gtest/gtest.h>

#include <array>
#include <map>
#include <string>
#include <vector>

#include "auv/firmware/core/config.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/authority.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sitl/one_process_run.hpp"

namespace {

namespace proto = auv::proto;
using auv::sim::can_node::NodeConfig;
using auv::sim::can_node::SimCanNode;
using auv::sim::can_node::TimeNs;

constexpr TimeNs kMs = 1'000'000;

struct NodeBench {
  auv::hal::VirtualBus bus{};
  auv::hal::VirtualBusNode* sim_port = bus.attach();
  auv::hal::VirtualBusNode* fw_port = bus.attach();
  auv::sim::ScenarioConfig scenario{};
  NodeConfig node{};
  proto::TxCounters tx;
  std::unique_ptr<SimCanNode> sim;
  std::vector<std::uint16_t> dvl_sample_ms;

  NodeBench() : NodeBench(NodeConfig{}) {}
  explicit NodeBench(const NodeConfig& cfg) : node(cfg) {
    node.arm_at_s = -1.0;
    node.start_trajectory_at_s = -1.0;
    sim = std::make_unique<SimCanNode>(
        scenario, node, auv::vehicle::cyclops_default_allocation(300.0), *sim_port, 0);
  }
  void send_setpoints(bool armed, double thrust_n) {
    for (std::uint8_t g = 0; g < auv::vehicle::kSetpointFrames; ++g) {
      proto::ThrusterSetpoints sp;
      sp.group = g;
      sp.armed = armed;
      sp.thrust_n.fill(thrust_n);
      fw_port->send(tx.encode(sp).frame);
    }
  }
  /// Runs the node for `ms` milliseconds in 5 ms periods; counts frames by ID on the fw side and
  /// keeps the sample_time_ms of every DVL frame in arrival order.
  std::map<std::uint32_t, int> run(TimeNs from_ms, TimeNs ms) {
    std::map<std::uint32_t, int> seen;
    for (TimeNs t = from_ms * kMs; t < (from_ms + ms) * kMs; t += 5 * kMs) {
      sim->receive(t, 0);
      sim->emit(t, false, 0);
      auv::hal::RxFrame rx;
      while (fw_port->receive(rx)) {
        ++seen[rx.frame.id];
        const auto dvl = proto::decode<proto::DvlVelocity>(rx.frame);
        if (dvl.ok())
          dvl_sample_ms.push_back(dvl.msg.sample_time_ms);
      }
      sim->advance_to(t + 5 * kMs);
    }
    return seen;
  }
};

/// Arm confirms (Command 0x020, command 6) the node sent during `ms` milliseconds from from_ms.
int confirms_sent(NodeBench& b, TimeNs from_ms, TimeNs ms) {
  int n = 0;
  for (TimeNs t = from_ms * kMs; t < (from_ms + ms) * kMs; t += 5 * kMs) {
    b.sim->receive(t, 0);
    b.sim->emit(t, false, 0);
    auv::hal::RxFrame rx;
    while (b.fw_port->receive(rx)) {
      const auto c = proto::decode<proto::Command>(rx.frame);
      n += c.ok() && c.msg.command == proto::CommandCode::kArmConfirm ? 1 : 0;
    }
    b.sim->advance_to(t + 5 * kMs);
  }
  return n;
}

// The scripted topside never confirms an arm challenge it did not request (another console's,
// or a stray frame's on the bus): counted; its own request's challenge it confirms once.
TEST(SimCanNode, ScriptedTopsideConfirmsOnlyTheChallengeItRequested) {
  NodeConfig cfg;
  NodeBench b(cfg);
  proto::CommandReply challenge;
  challenge.command = proto::CommandCode::kArm;
  challenge.outcome = proto::CommandOutcome::kChallenge;
  challenge.nonce = 0x123456;
  challenge.validity_ms = 1000;
  b.fw_port->send(b.tx.encode(challenge).frame);
  EXPECT_EQ(confirms_sent(b, 0, 100), 0);
  EXPECT_EQ(b.sim->counters().challenges_ignored, 1U);
  EXPECT_EQ(b.sim->counters().arm_confirms_sent, 0U);

  cfg.arm_at_s = 0.2;  // its own request at 0.2 s, answered by the challenge below
  NodeBench own(cfg);
  own.sim = std::make_unique<SimCanNode>(
      own.scenario, cfg, auv::vehicle::cyclops_default_allocation(300.0), *own.sim_port, 0);
  EXPECT_EQ(confirms_sent(own, 0, 300), 0);
  own.fw_port->send(own.tx.encode(challenge).frame);
  own.fw_port->send(own.tx.encode(challenge).frame);  // a second one (a replay): not confirmed
  EXPECT_EQ(confirms_sent(own, 300, 100), 1);
  EXPECT_EQ(own.sim->counters().arm_confirms_sent, 1U);
  EXPECT_EQ(own.sim->counters().challenges_ignored, 1U);
}

// Over one second each sensor sends at its configured rate.
TEST(SimCanNode, SensorsSendAtTheirRates) {
  NodeBench b;
  const auto seen = b.run(0, 1000);
  EXPECT_EQ(seen.at(0x220), 4);   // DVL 4 Hz
  EXPECT_EQ(seen.at(0x230), 4);   // position 4 Hz
  EXPECT_EQ(seen.at(0x210), 20);  // depth 20 Hz (the t = 1.0 s sample is released later)
  EXPECT_EQ(seen.at(0x200), 50);  // AHRS 50 Hz
}

// The first DVL frame appears only after its 60 ms latency.
TEST(SimCanNode, DvlFrameIsReleasedAfterItsLatency) {
  NodeBench b;
  EXPECT_EQ(b.run(0, 60).count(0x220), 0U);
  EXPECT_EQ(b.run(60, 5).at(0x220), 1);
}

// Armed fresh setpoints drive the thrusters through the first-order lag; once the setpoints
// are older than 200 ms the ESCs stop them.
TEST(SimCanNode, EscZeroesStaleSetpoints) {
  NodeBench b;
  b.send_setpoints(true, 100.0);
  b.run(0, 150);
  EXPECT_GT(b.sim->thrust_n()(0), 90.0);  // 3 time constants of 50 ms
  b.run(150, 400);                        // no new setpoints: stale after 200 ms
  EXPECT_LT(std::abs(b.sim->thrust_n()(0)), 1.0);
  EXPECT_GT(b.sim->counters().esc_timeouts, 0U);
}

// With the scripted topside off (a bench commanded by auv-topside) the node never answers the
// operator's challenge: no Command frame at all, so nothing collides with the console's confirm.
TEST(SimCanNode, ScriptedTopsideOffConfirmsNoChallenge) {
  NodeBench b;  // arm_at_s = -1
  proto::CommandReply challenge;
  challenge.command = proto::CommandCode::kArm;
  challenge.outcome = proto::CommandOutcome::kChallenge;
  challenge.nonce = 0x123456;
  challenge.validity_ms = 1000;
  b.fw_port->send(b.tx.encode(challenge).frame);
  const std::map<std::uint32_t, int> seen = b.run(0, 1000);
  EXPECT_EQ(seen.count(0x020), 0U);
  EXPECT_EQ(b.sim->counters().arm_confirms_sent, 0U);
}

// Disarmed setpoints give zero thrust whatever their values.
TEST(SimCanNode, DisarmedSetpointsGiveZeroThrust) {
  NodeBench b;
  for (TimeNs t = 0; t < 200; t += 50) {
    b.send_setpoints(false, 250.0);
    b.run(t, 50);
  }
  EXPECT_EQ(b.sim->thrust_n()(0), 0.0);
}

// Saturation: a setpoint above max_thrust_n is limited by the ESC.
TEST(SimCanNode, ThrustIsSaturatedAtTheThrusterLimit) {
  NodeBench b;
  for (TimeNs t = 0; t < 500; t += 50) {
    b.send_setpoints(true, 900.0);
    b.run(t, 50);
  }
  EXPECT_LE(b.sim->thrust_n()(0), 300.0 + 1e-9);
  EXPECT_GT(b.sim->thrust_n()(0), 290.0);
}

// A 3 Hz DVL (333.33 ms, not a whole number of 5 ms ticks) gives exactly 3 samples in every
// simulated second over 10 s, sample k on the first tick at or after k * 1000 / 3 ms.
TEST(SimCanNode, ThreeHzDvlSamplesThreeTimesEverySecond) {
  NodeConfig cfg;
  cfg.dvl.rate_hz = 3.0;
  cfg.dvl.latency_ms = 0.0;
  NodeBench b(cfg);
  b.run(0, 10'000);
  ASSERT_EQ(b.dvl_sample_ms.size(), 30U);
  std::array<int, 10> per_second{};
  for (std::size_t k = 0; k < b.dvl_sample_ms.size(); ++k) {
    const auto ticks = static_cast<std::uint16_t>((k * 200U + 2U) / 3U);  // ceil(k * 200 / 3)
    EXPECT_EQ(b.dvl_sample_ms[k], ticks * 5U) << "sample " << k;
    ++per_second.at(b.dvl_sample_ms[k] / 1000U);
  }
  for (std::size_t s = 0; s < per_second.size(); ++s)
    EXPECT_EQ(per_second[s], 3) << "second " << s;
  EXPECT_EQ(b.dvl_sample_ms[1], 335U);
  EXPECT_EQ(b.dvl_sample_ms[2], 670U);
  EXPECT_EQ(b.dvl_sample_ms[3], 1000U);
}

std::string node_toml(const std::string& dvl_rate) {
  return "[clock]\ntick_ms = 5.0\n"
         "[dvl]\nrate_hz = " +
         dvl_rate +
         "\nlatency_ms = 60.0\nnoise_m_s = 0.0\nping_ms = 100.0\ndropout_start_s = -1.0\n"
         "dropout_end_s = -1.0\n"
         "[position]\nrate_hz = 4.0\nlatency_ms = 60.0\nnoise_m = 0.0\ndrops_with_dvl = true\n"
         "[depth]\nrate_hz = 20.0\nlatency_ms = 10.0\nnoise_m = 0.0\n"
         "[ahrs]\nrate_hz = 50.0\nlatency_ms = 5.0\nheading_noise_rad = 0.0\n"
         "yaw_rate_noise_rad_s = 0.0\nyaw_rate_bias_rad_s = 0.0\n"
         "yaw_rate_bias_walk_rad_s_rt_s = 0.0\naccel = true\naccel_noise_m_s2 = 0.0\n"
         "accel_bias_m_s2 = 0.0\naccel_bias_walk_m_s2_rt_s = 0.0\n"
         "[thrusters]\ntime_constant_s = 0.05\nesc_setpoint_timeout_ms = 200.0\n"
         "telemetry_period_ms = 100.0\n"
         "[heartbeat]\nperiod_ms = 1000.0\nstop_at_s = -1.0\ntopside = false\n"
         "[topside]\narm_at_s = 0.5\nstart_trajectory_at_s = 1.0\nmac_key = \"\"\n"
         "[noise]\nseed = 1\n"
         "[time]\nfollow_time_sync = true\nfree_running = []\nfree_running_offset_ms = 0.0\n";
}

// A rate whose period is not a whole number of ticks is accepted; the tick rate itself too.
TEST(SimCanNodeConfig, AcceptsRatesUpToTheTickRate) {
  for (const char* rate : {"3.0", "7.3", "200.0"}) {
    NodeConfig c;
    std::string error;
    EXPECT_TRUE(auv::sim::can_node::parse_node_config(node_toml(rate), c, error))
        << rate << ": " << error;
    EXPECT_DOUBLE_EQ(c.dvl.rate_hz, std::stod(rate));
  }
}

// Non-positive, non-finite and above-tick-rate rates are refused with the field named.
TEST(SimCanNodeConfig, RejectsBadRates) {
  for (const char* rate : {"0.0", "-3.0", "nan", "inf", "201.0"}) {
    NodeConfig c;
    std::string error;
    EXPECT_FALSE(auv::sim::can_node::parse_node_config(node_toml(rate), c, error)) << rate;
    EXPECT_NE(error.find("dvl.rate_hz"), std::string::npos) << rate << ": " << error;
  }
}

// position.rate_hz = 0 is the node without a position system: accepted, and no PositionFix
// frame is ever sent; a rate between 0 and the minimum is refused with the key named.
TEST(SimCanNodeConfig, PositionRateZeroMeansNoPositionSystem) {
  std::string t = node_toml("4.0");
  const std::string from = "[position]\nrate_hz = 4.0";
  t.replace(t.find(from), from.size(), "[position]\nrate_hz = 0.0");
  NodeConfig c;
  std::string error;
  ASSERT_TRUE(auv::sim::can_node::parse_node_config(t, c, error)) << error;
  EXPECT_EQ(c.position.rate_hz, 0.0);
  NodeBench b(c);
  const auto seen = b.run(0, 2000);
  EXPECT_EQ(seen.count(0x230), 0U);
  EXPECT_GT(seen.at(0x220), 0);  // the DVL still sends
  std::string slow = node_toml("4.0");
  slow.replace(slow.find(from), from.size(), "[position]\nrate_hz = 0.001");
  EXPECT_FALSE(auv::sim::can_node::parse_node_config(slow, c, error));
  EXPECT_NE(error.find("position.rate_hz must be 0 (no position fix)"), std::string::npos) << error;
}

// Every time and physical value is bounded where it is parsed, with the key named: a tick
// rounding to 0 ns (a division by zero in the one-process run), a rate whose period overflows
// llround, offsets and scripted times that overflow the ns conversion, absurd sigmas.
TEST(SimCanNodeConfig, EveryValueIsBounded) {
  const std::string base = node_toml("4.0");
  const auto error_for = [&](const std::string& from, const std::string& to) {
    std::string t = base;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << "test bug: " << from;
    t.replace(at, from.size(), to);
    NodeConfig c;
    std::string error;
    EXPECT_FALSE(auv::sim::can_node::parse_node_config(t, c, error)) << to;
    return error;
  };
  EXPECT_EQ(error_for("tick_ms = 5.0", "tick_ms = 1e-300"),
            "node config: clock.tick_ms must be in [0.1, 1000], got 1e-300");
  EXPECT_EQ(error_for("rate_hz = 4.0\nlatency_ms = 60.0\nnoise_m_s",
                      "rate_hz = 1e-300\nlatency_ms = 60.0\nnoise_m_s"),
            "node config: dvl.rate_hz must be in [0.01, 10000], got 1e-300");
  EXPECT_EQ(error_for("latency_ms = 10.0", "latency_ms = 1e300"),
            "node config: depth.latency_ms must be in [0, 10000], got 1e+300");
  EXPECT_EQ(error_for("free_running_offset_ms = 0.0", "free_running_offset_ms = 1e300"),
            "node config: time.free_running_offset_ms must be in [-8.64e+07, 8.64e+07], got "
            "1e+300");
  EXPECT_EQ(error_for("arm_at_s = 0.5", "arm_at_s = 1e300"),
            "node config: topside.arm_at_s must be in [-86400, 86400], got 1e+300");
  EXPECT_EQ(error_for("period_ms = 1000.0", "period_ms = 1e-300"),
            "node config: heartbeat.period_ms must be in [10, 60000], got 1e-300");
  EXPECT_EQ(error_for("esc_setpoint_timeout_ms = 200.0", "esc_setpoint_timeout_ms = 1e300"),
            "node config: thrusters.esc_setpoint_timeout_ms must be in [1, 600000], got 1e+300");
  EXPECT_EQ(error_for("time_constant_s = 0.05", "time_constant_s = 1e300"),
            "node config: thrusters.time_constant_s must be in (0, 10], got 1e+300");
  EXPECT_EQ(error_for("heading_noise_rad = 0.0", "heading_noise_rad = 1e300"),
            "node config: ahrs.heading_noise_rad must be in [0, 1000], got 1e+300");
}

// The text is UTF-8-checked before toml++ sees it; a directory or missing path says so.
TEST(SimCanNodeConfig, InvalidUtf8AndDirectoriesAreRefused) {
  NodeConfig c;
  std::string error;
  EXPECT_FALSE(
      auv::sim::can_node::parse_node_config(node_toml("4.0") + "# \xE0\x80\x80\n", c, error));
  EXPECT_EQ(error, "node config: invalid UTF-8 at byte offset " +
                       std::to_string(node_toml("4.0").size() + 2));
  EXPECT_FALSE(auv::sim::can_node::load_node_config("/", c, error));
  EXPECT_EQ(error, "node config: /: is a directory, not a file");
  EXPECT_FALSE(auv::sim::can_node::load_node_config("/nonexistent/node.toml", c, error));
  EXPECT_EQ(error, "node config: /nonexistent/node.toml: no such file");
}

// --- Time base: the node as a TimeSync follower ------------------------------------------------

/// The node on the virtual bus (bus time = the firmware's clock), with auv-fw's TimeSync every
/// 500 ms from the firmware side. Records every DVL and AHRS frame's sample_time with the bus
/// time it arrived at (latency 0: arrival = sample instant).
struct FollowBench {
  NodeBench b;
  std::vector<std::pair<TimeNs, std::uint16_t>> dvl;   ///< (arrival ms, sample_time)
  std::vector<std::pair<TimeNs, std::uint16_t>> ahrs;  ///< (arrival ms, sample_time)
  std::uint8_t seq = 0;
  proto::TxCounters tx;

  static NodeConfig zero_latency(NodeConfig c) {
    c.dvl.latency_ms = 0.0;
    c.ahrs.latency_ms = 0.0;
    return c;
  }
  /// own: the node's clock is its own, `offset_ms` from the bus's (real time); else bus time.
  FollowBench(const NodeConfig& cfg, bool own, TimeNs offset_ms) : b(zero_latency(cfg)) {
    b.sim = std::make_unique<SimCanNode>(
        b.scenario, b.node, auv::vehicle::cyclops_default_allocation(300.0), *b.sim_port, 0,
        auv::sim::can_node::NodeClock{own, offset_ms * kMs});
  }

  void run(TimeNs ms) {
    for (TimeNs t = 0; t < ms * kMs; t += 5 * kMs) {
      b.bus.set_time_ns(t);
      if (t % (500 * kMs) == 0) {
        const proto::TimeSync m{t > 0, seq, static_cast<std::uint64_t>((t - 500 * kMs) / 1000)};
        b.fw_port->send(tx.encode(m).frame);
        seq = static_cast<std::uint8_t>((seq + 1U) % 128U);
      }
      b.sim->receive(t, 0);
      b.sim->emit(t, false, 0);
      auv::hal::RxFrame rx;
      while (b.fw_port->receive(rx)) {
        if (const auto d = proto::decode<proto::DvlVelocity>(rx.frame); d.ok())
          dvl.emplace_back(t / kMs, d.msg.sample_time_ms);
        if (const auto a = proto::decode<proto::Ahrs>(rx.frame); a.ok())
          ahrs.emplace_back(t / kMs, a.msg.sample_time_ms);
      }
      b.sim->advance_to(t + 5 * kMs);
    }
  }
};

std::uint16_t low14(TimeNs ms) {
  return static_cast<std::uint16_t>(((ms % 16384) + 16384) % 16384);
}

// Own clock 7.3 s ahead: until the follower locks (the third TimeSync, at 1 s) samples carry the
// node's own time and are counted; from then on the firmware's time, to the ms.
TEST(SimCanNodeTimeSync, FollowsTimeSyncAndStampsInFirmwareTime) {
  FollowBench f{NodeConfig{}, true, 7'300};
  f.run(3'000);
  ASSERT_EQ(f.dvl.size(), 12U);
  for (const auto& [arrival_ms, st] : f.dvl) {
    if (arrival_ms <= 1'000) {  // the 1 s sample was taken before that TimeSync arrived
      EXPECT_EQ(st, low14(arrival_ms + 7'300)) << arrival_ms;
    } else {
      EXPECT_EQ(st, low14(arrival_ms)) << arrival_ms;
    }
  }
  const auto report = f.b.sim->time_sync_report();
  EXPECT_TRUE(report.following);
  EXPECT_TRUE(report.synchronized);
  EXPECT_EQ(report.offset_ns, -7'300 * kMs);
  EXPECT_EQ(report.true_offset_ns, -7'300 * kMs);
  EXPECT_EQ(report.max_abs_error_ns, 0);
  EXPECT_EQ(f.b.sim->time_sync().counters().received, 6U);
  // Samples at 0 .. 1 s: DVL at 0, 250, .., 1000 ms; AHRS and AhrsMotion (50 Hz) 51 each;
  // depth 21; position 5.
  EXPECT_EQ(f.b.sim->counters().unsynchronized_samples, 5U + 51U + 51U + 21U + 5U);
}

// A free-running sensor keeps its own clock (+ free_running_offset_ms) whether the node follows
// or not, in lock-step too; the other sensors are unaffected.
TEST(SimCanNodeTimeSync, FreeRunningSensorIgnoresTimeSync) {
  NodeConfig cfg;
  cfg.free_running[0] = true;  // the DVL
  cfg.free_running_offset_ms = 5'000.0;
  FollowBench rt{cfg, true, 7'300};
  rt.run(2'000);
  for (const auto& [arrival_ms, st] : rt.dvl)
    EXPECT_EQ(st, low14(arrival_ms + 12'300)) << arrival_ms;
  ASSERT_FALSE(rt.ahrs.empty());
  EXPECT_EQ(rt.ahrs.back().second, low14(rt.ahrs.back().first));  // followed
  // (the sample at 2 s is taken but not yet sent when the run ends)
  EXPECT_EQ(rt.b.sim->counters().free_running_samples, rt.dvl.size() + 1U);

  FollowBench lockstep{cfg, false, 0};  // lock-step: the node's clock is bus time
  lockstep.run(1'000);
  for (const auto& [arrival_ms, st] : lockstep.dvl)
    EXPECT_EQ(st, low14(arrival_ms + 5'000)) << arrival_ms;
  for (const auto& [arrival_ms, st] : lockstep.ahrs)
    EXPECT_EQ(st, low14(arrival_ms)) << arrival_ms;
  EXPECT_FALSE(lockstep.b.sim->time_sync_report().following);
  EXPECT_EQ(lockstep.b.sim->time_sync().counters().received, 0U);
}

// follow_time_sync = false: the node keeps stamping its own clock.
TEST(SimCanNodeTimeSync, NotFollowingKeepsTheOwnClock) {
  NodeConfig cfg;
  cfg.follow_time_sync = false;
  FollowBench f{cfg, true, 7'300};
  f.run(2'000);
  for (const auto& [arrival_ms, st] : f.dvl)
    EXPECT_EQ(st, low14(arrival_ms + 7'300)) << arrival_ms;
  EXPECT_EQ(f.b.sim->counters().unsynchronized_samples, 0U);
}

// The node config's [time] section: strict, sensor names checked.
TEST(SimCanNodeConfig, TimeSectionIsChecked) {
  std::string base = node_toml("4.0");
  NodeConfig c;
  std::string error;
  ASSERT_TRUE(auv::sim::can_node::parse_node_config(base, c, error)) << error;
  EXPECT_TRUE(c.follow_time_sync);
  EXPECT_FALSE(c.free_running[0]);
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = base;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  ASSERT_TRUE(auv::sim::can_node::parse_node_config(
      replaced("free_running = []", "free_running = [\"dvl\", \"ahrs\"]"), c, error))
      << error;
  EXPECT_TRUE(c.free_running[0]);
  EXPECT_FALSE(c.free_running[1]);
  EXPECT_TRUE(c.free_running[3]);
  EXPECT_FALSE(auv::sim::can_node::parse_node_config(
      replaced("free_running = []", "free_running = [\"gps\"]"), c, error));
  EXPECT_EQ(error,
            "node config: time.free_running[0] must be one of \"dvl\", \"position\", "
            "\"depth\", \"ahrs\"");
  EXPECT_FALSE(auv::sim::can_node::parse_node_config(
      replaced("follow_time_sync = true", "follow_time_sync = 1"), c, error));
  EXPECT_EQ(error, "node config: time.follow_time_sync must be true or false");
}

// End to end in one process (lock-step): a DVL that cannot follow (free-running clock 5 s off),
// stamped on reception by auv-fw with its validity-to-frame latency (the simulated DVL stamps
// the middle of its 100 ms ping and sends 60 ms after its end: 47.5 + 60 ms), is estimated and
// tracked as well as the default run's DVL; the in-process bus stamps each frame at its release
// time, as a real bus would. With the latency wrong by the 47.5 ms (60 ms configured) the DVL is
// inconsistent with the acceleration: the time base matters, and the filter says so.
TEST(SimCanNodeTimeSync, ReceiveStampingRescuesAFreeRunningDvlEndToEnd) {
  const auv::sim::ScenarioLoad sl = auv::sim::load_scenario_file(AUV_TEST_SCENARIO, {});
  ASSERT_TRUE(sl.config) << sl.error;
  auv::firmware::FirmwareConfig fw;
  std::string error;
  ASSERT_TRUE(auv::firmware::load_config(AUV_FW_DEFAULT_CONFIG, fw, error)) << error;
  NodeConfig node;
  ASSERT_TRUE(auv::sim::can_node::load_node_config(AUV_SIM_CAN_DEFAULT_NODE_CONFIG, node, error))
      << error;
  const auv::sim::can_node::CanRunOptions options;
  const auto reference = auv::sitl::run_one_process(*sl.config, node, fw, options);
  ASSERT_TRUE(reference.ok) << reference.error;

  node.free_running[0] = true;
  node.free_running_offset_ms = 5'000.0;
  const double validity_to_frame_ms = (node.dvl_ping_ms - node.tick_ms) / 2.0 + node.dvl.latency_ms;
  fw.time.stamp[0] = {auv::firmware::StampSource::kReceive, validity_to_frame_ms};
  const auto stamped = auv::sitl::run_one_process(*sl.config, node, fw, options);
  ASSERT_TRUE(stamped.ok) << stamped.error;
  EXPECT_GT(stamped.free_running_samples, 0U);
  EXPECT_EQ(stamped.steps.back().firmware_mode, 3U);  // tracking
  EXPECT_EQ(stamped.missed_steps, 0U);
  EXPECT_LT(stamped.position_rms_m, 1.2 * reference.position_rms_m);
  EXPECT_LT(stamped.estimation.velocity_rms_m_s, 1.5 * reference.estimation.velocity_rms_m_s);

  fw.time.stamp[0].receive_latency_ms = node.dvl.latency_ms;
  const auto late = auv::sitl::run_one_process(*sl.config, node, fw, options);
  ASSERT_TRUE(late.ok) << late.error;
  // Stamped with the wrong latency, the DVL disagrees with the integrated acceleration: the
  // filter's consistency test marks it (it used to be fused, the velocity error 10 times the
  // reference's, while the firmware kept tracking) and the firmware fails safe.
  EXPECT_EQ(late.steps.back().firmware_mode, 4U);  // failsafe
}

// Command authority end to end (one process, lock-step): the simulator's scripted topside
// completes the arm handshake in plain mode; with the same key on both sides (authenticated
// mode: sealed Commands, SyncAuth after every Sync) the run tracks exactly as in plain mode; with
// different keys no Sync verifies, so no firmware step runs and the vehicle never arms.
TEST(SimCanNodeAuthority, HandshakeAndMacsEndToEnd) {
  const auv::sim::ScenarioLoad sl =
      auv::sim::load_scenario_file(AUV_TEST_SCENARIO, {"sim.duration_s=12"});
  ASSERT_TRUE(sl.config) << sl.error;
  auv::firmware::FirmwareConfig fw;
  std::string error;
  ASSERT_TRUE(auv::firmware::load_config(AUV_FW_DEFAULT_CONFIG, fw, error)) << error;
  NodeConfig node;
  ASSERT_TRUE(auv::sim::can_node::load_node_config(AUV_SIM_CAN_DEFAULT_NODE_CONFIG, node, error))
      << error;
  const auv::sim::can_node::CanRunOptions options;
  const auto plain = auv::sitl::run_one_process(*sl.config, node, fw, options);
  ASSERT_TRUE(plain.ok) << plain.error;
  EXPECT_EQ(plain.steps.back().firmware_mode, 3U);  // tracking

  const auto key = *auv::proto::auth::parse_key_hex("0f0e0d0c0b0a09080706050403020100");
  fw.authority.authenticated = true;
  fw.authority.key = key;
  node.authenticated = true;
  node.mac_key = key;
  const auto sealed = auv::sitl::run_one_process(*sl.config, node, fw, options);
  ASSERT_TRUE(sealed.ok) << sealed.error;
  EXPECT_EQ(sealed.steps.back().firmware_mode, 3U);
  EXPECT_EQ(sealed.missed_steps, 0U);
  EXPECT_DOUBLE_EQ(sealed.position_rms_m, plain.position_rms_m);

  NodeConfig wrong = node;
  wrong.mac_key[3] ^= 0x10U;
  const auto refused = auv::sitl::run_one_process(*sl.config, wrong, fw, options);
  EXPECT_GT(refused.steps.size(), 100U);
  for (const auto& st : refused.steps) {
    EXPECT_NE(st.firmware_mode, 2U);
    EXPECT_NE(st.firmware_mode, 3U);
  }
}

}  // namespace
