// One CAN case as `auv-sim can` and `auv-sim sweep` (runner = "can") run it: the scenario, the
// node config and the auv-fw config, each with its own --set overrides through its own
// schema-checked reader; the one-process run; the honest scores (from the firmware's own
// trajectory start) beside the scripted-start score and the direct loop over the same window.
// Host code (allocates, parses text).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "auv/firmware/core/config.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sim/sweep.hpp"
#include "auv/sim/vehicle_thrusters.hpp"
#include "auv/sitl/one_process_run.hpp"

namespace auv::sitl {

/// --set assignments by the file they override: "node.<table>.<key>=v" the node config,
/// "fw.<table>.<key>=v" the auv-fw config (the prefix removed), anything else the scenario.
struct SplitOverrides {
  std::vector<std::string> scenario;
  std::vector<std::string> node;
  std::vector<std::string> fw;
};
SplitOverrides split_overrides(const std::vector<std::string>& all);

/// Reads the node config at `path` with `overrides` ("dvl.rate_hz=1", no prefix) applied to its
/// TOML before parse_node_config() checks it: an unknown key or a bad value is refused with the
/// key named. false with `error` ("<path> (with --set node.dvl.rate_hz=1): node config: ...").
bool load_node_config_with(const std::string& path, const std::vector<std::string>& overrides,
                           sim::can_node::NodeConfig& out, std::string& error);
/// The same for the auv-fw config through firmware::parse_config().
bool load_fw_config_with(const std::string& path, const std::vector<std::string>& overrides,
                         firmware::FirmwareConfig& out, std::string& error);

/// The three inputs of a CAN run, loaded and checked.
struct CanCaseSetup {
  sim::ScenarioConfig scenario;
  sim::can_node::NodeConfig node;
  firmware::FirmwareConfig fw;
};
/// Loads the scenario, the node config and the auv-fw config with the overrides (split as
/// split_overrides() does). false with the first error, naming the file and the key.
bool load_can_case(const std::string& scenario_path, const std::string& fw_config_path,
                   const std::string& node_config_path, const std::vector<std::string>& overrides,
                   CanCaseSetup& out, std::string& error);

/// A finished CAN run and what it is compared with.
struct CanEvaluation {
  sim::can_node::CanRunResult run;  ///< scores from the firmware's start (CanRunResult)
  FirmwareOutcome firmware{};       ///< one process only
  std::size_t tracking_steps = 0;   ///< rows in ControllerStatus mode kTracking
  /// The direct loop of the same scenario and law over the same trajectory-time window
  /// (sim::direct_loop_window at the firmware's start; the scripted start when it never
  /// tracked).
  sim::DirectLoopResult direct;
  double ratio = 0.0;          ///< run.position_rms_m / direct RMS (NaN without either)
  bool scores_differ = false;  ///< sim::can_node::scores_differ(): print the WARNING
};

/// Scores a finished run (one process or two) against the direct loop over its window.
CanEvaluation evaluate_can_run(const CanCaseSetup& setup, sim::can_node::CanRunResult run);

/// One process, lock-step, no traffic log unless options.log_path is set.
CanEvaluation run_can_case(const CanCaseSetup& setup, const sim::can_node::CanRunOptions& options);

/// A position RMS for the summary: "%.4f" of it, or why there is none ("n/a (...)": the firmware
/// never tracked, or tracked only within the transient the score skips), never "nan".
std::string score_text(double rms_m, std::size_t scored_rows, std::size_t tracking_rows,
                       double transient_s);

/// The sweep's row of an evaluation.
sim::CanCaseMetrics case_metrics(const CanEvaluation& e);

/// The CanCaseRunner auv-sim hands to its sweep command: load_can_case() and run_can_case()
/// (no traffic log). Stateless, so safe from any number of threads.
std::unique_ptr<sim::CanCaseRunner> make_can_case_runner();

}  // namespace auv::sitl
