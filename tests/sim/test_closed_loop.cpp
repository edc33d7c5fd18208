// Closed loop: every shipped scenario, run in lock-step with the real controllers, meets the
// tracking bounds justified in docs/results.md ("Tracking bounds the tests enforce").
#include <gtest/gtest.h>

#include <string>

#include "auv/sim/measurement.hpp"
#include "auv/sim/output.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace {

using auv::control::ControllerKind;
using auv::sim::ControllerMetrics;

const std::string kDir = AUV_SIM_SCENARIO_DIR;

std::vector<ControllerMetrics> run_metrics(const std::string& name,
                                           const std::vector<std::string>& sets = {}) {
  const auv::sim::ScenarioLoad load =
      auv::sim::load_scenario_file(kDir + "/" + name + ".toml", sets);
  EXPECT_TRUE(load.config.has_value()) << load.error;
  if (!load.config) {
    return {};
  }
  auv::sim::IdealMeasurement meas;
  const auv::sim::ScenarioRun run = auv::sim::run_scenario(*load.config, meas);
  return auv::sim::compute_metrics(*load.config, run);
}

const ControllerMetrics& of(const std::vector<ControllerMetrics>& all, ControllerKind k) {
  for (const ControllerMetrics& m : all) {
    if (m.kind == k) {
      return m;
    }
  }
  ADD_FAILURE() << "controller missing from run";
  return all.front();
}

}  // namespace
