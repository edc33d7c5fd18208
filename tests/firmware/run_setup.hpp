// The configurations of a one-process run in tests: a shipped scenario with overrides, the
// simulator's default node config and the firmware's shipped config (each load failure is a
// test failure naming the file's error).
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "auv/firmware/core/config.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::test {

struct RunSetup {
  sim::ScenarioConfig scenario;
  sim::can_node::NodeConfig node;
  firmware::FirmwareConfig fw;
};

/// `scenario` is a file name below sim_host/scenarios (AUV_SIM_SCENARIO_DIR).
inline RunSetup load_run_setup(const std::string& scenario,
                               const std::vector<std::string>& overrides = {}) {
  RunSetup s;
  const sim::ScenarioLoad l =
      sim::load_scenario_file(std::string(AUV_SIM_SCENARIO_DIR) + "/" + scenario, overrides);
  EXPECT_TRUE(l.config.has_value()) << l.error;
  if (l.config) {
    s.scenario = *l.config;
  }
  std::string err;
  EXPECT_TRUE(sim::can_node::load_node_config(AUV_SIM_CAN_DEFAULT_NODE_CONFIG, s.node, err)) << err;
  EXPECT_TRUE(firmware::load_config(AUV_FW_DEFAULT_CONFIG, s.fw, err)) << err;
  return s;
}

}  // namespace auv::test
