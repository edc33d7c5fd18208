// The simulator's CAN node as the firmware sees it: sensor rates and latency, ESC behaviour.
#include "auv/sim/can_node/sim_can_node.hpp"

#include <gtest/gtest.h>

#include <map>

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

  NodeBench() {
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
  /// Runs the node for `ms` milliseconds in 5 ms periods; counts frames by ID on the fw side.
  std::map<std::uint32_t, int> run(TimeNs from_ms, TimeNs ms) {
    std::map<std::uint32_t, int> seen;
    for (TimeNs t = from_ms * kMs; t < (from_ms + ms) * kMs; t += 5 * kMs) {
      sim->receive(t, 0);
      sim->emit(t, false, 0);
      auv::hal::RxFrame rx;
      while (fw_port->receive(rx))
        ++seen[rx.frame.id];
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

}  // namespace
