// Scenario files: one TOML file per simulated experiment (sim_host/scenarios/*.toml). The full
// key list with units and defaults is in docs/simulator.md. Loading is strict: an unknown key, a
// wrong type, an out-of-range value, a missing or unparsable file, or a controller config that
// auv::control::validate() refuses is an error whose message names the file and the key.
// Host-only code (allocates, parses text); never called on a real-time path.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "auv/control/controller.hpp"
#include "auv/control/reference.hpp"
#include "auv/control/types.hpp"
#include "auv/sim/disturbance.hpp"
#include "auv/sim/plant.hpp"

namespace auv::sim {

/// Bounds of [sim] (docs/simulator.md): one hour simulated, Ts from 1 ms (the firmware loop's
/// shortest period) to 1 s, and at most kMaxSamples samples (about 310 bytes per sample and
/// controller in memory, plus the CSV).
inline constexpr double kMaxDurationS = 3600.0;
inline constexpr double kMinSamplePeriodS = 1.0e-3;
inline constexpr double kMaxSamplePeriodS = 1.0;
inline constexpr std::size_t kMaxSamples = 200'000;

struct SimSettings {
  double duration_s = 40.0;         ///< simulated time; samples at k * sample_period_s, k = 0..N
  double sample_period_s = 0.05;    ///< Ts: controller period, ZOH period of the force
  double inner_step_max_s = 0.001;  ///< largest RK4 step inside one period (<= 1 ms)
  double transient_s = 5.0;         ///< metrics "after transient" use t >= transient_s
  std::vector<control::ControllerKind> controllers = {
      control::ControllerKind::kFullModelGsta, control::ControllerKind::kNominalGsta,
      control::ControllerKind::kGstaTde, control::ControllerKind::kPid};
};

struct ScenarioConfig {
  std::string name;         ///< file stem, e.g. "spiral_disturbed_ts50"
  std::string description;  ///< free text from the file
  SimSettings sim;
  control::VehicleParams plant{};  ///< the true vehicle (also the oracle's model)
  PlantState initial{};
  DisturbanceConfig disturbance{};
  control::TrajectoryConfig trajectory{};
  /// Gains shared by all controllers; kind, dt_s and model are set per run by
  /// controller_config().
  control::ControllerConfig controller{};
};

/// Result of loading: either a config or an error message naming the file and key.
struct ScenarioLoad {
  std::optional<ScenarioConfig> config;
  std::string error;
};

/// Loads `path` and applies `overrides` ("dotted.key=value", value in TOML syntax; a bare word
/// is taken as a string, a number given for a 4-vector key sets all four components).
ScenarioLoad load_scenario_file(const std::string& path, const std::vector<std::string>& overrides);
/// Same from text; `source_name` names it in error messages and gives the scenario name.
ScenarioLoad load_scenario_text(std::string_view text, const std::string& source_name,
                                const std::vector<std::string>& overrides);

/// Parses "a,b,c" of controller names (see control::to_string(ControllerKind)); empty optional
/// plus `error` set on an unknown or duplicated name.
std::optional<std::vector<control::ControllerKind>> parse_controller_list(std::string_view list,
                                                                          std::string& error);

/// The resolved scenario as TOML with every key (file values, --set overrides and defaults), in
/// the file format: load_scenario_text(to_toml(c)) gives c back. Numbers are printed with the
/// fewest significant digits (15-17) that read back exactly.
std::string to_toml(const ScenarioConfig& c);

/// The config one controller run uses: scenario gains, the given kind, dt_s = Ts and the true
/// plant parameters as the oracle's model.
control::ControllerConfig controller_config(const ScenarioConfig& scenario,
                                            control::ControllerKind kind);

}  // namespace auv::sim
