// The simulator's CAN node as the firmware sees it: sensor rates and latency, ESC behaviour.
#include "auv/sim/can_node/sim_can_node.hpp"

#include <gtest/gtest.h>

#include <array>
#include <map>
#include <string>
#include <vector>

#include "auv/hal/virtual_bus.hpp"

namespace {

namespace proto = auv::hal::proto;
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
  std::uint8_t counter = 0;
  std::unique_ptr<SimCanNode> sim;
  std::vector<std::uint16_t> dvl_sample_ms;

  NodeBench() : NodeBench(NodeConfig{}) {}
  explicit NodeBench(const NodeConfig& cfg) : node(cfg) {
    node.arm_at_s = -1.0;
    node.start_trajectory_at_s = -1.0;
    sim = std::make_unique<SimCanNode>(
        scenario, node, auv::firmware::cyclops_default_allocation(300.0), *sim_port, 0);
  }
  void send_setpoints(bool armed, double thrust_n) {
    for (std::uint8_t g = 0; g < auv::firmware::kSetpointFrames; ++g) {
      proto::ThrusterSetpoints sp;
      sp.group = g;
      sp.armed = armed;
      sp.thrust_n.fill(thrust_n);
      fw_port->send(proto::encode(sp, counter).frame);
    }
    counter = static_cast<std::uint8_t>((counter + 1U) % 16U);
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
         "[topside]\narm_at_s = 0.5\nstart_trajectory_at_s = 1.0\n"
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

}  // namespace
