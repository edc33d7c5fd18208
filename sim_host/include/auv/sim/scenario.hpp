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
#include "auv/sim/measurement.hpp"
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

/// [model_error]: how the simulated vehicle differs from the model the controllers are given.
/// Every simulated parameter is the [plant] value times its factor; `mass` and `damping`
/// multiply all four masses / all eight damping coefficients on top of the per-parameter
/// factors. All 1 = the controllers' model is exact (the paper's set-up). E.g. mass = 1.3: the
/// vehicle is 30 % heavier (added mass included) than every law that uses a model believes.
struct ModelError {
  double mass = 1.0;
  double damping = 1.0;
  double m_u = 1.0;
  double m_v = 1.0;
  double m_w = 1.0;
  double i_r = 1.0;
  double k_u = 1.0;
  double k_uu = 1.0;
  double k_v = 1.0;
  double k_vv = 1.0;
  double k_w = 1.0;
  double k_ww = 1.0;
  double k_r = 1.0;
  double k_rr = 1.0;
  double buoyancy_w = 1.0;
};

/// The simulated vehicle: `model` with every parameter scaled by its [model_error] factor.
control::VehicleParams apply_model_error(const control::VehicleParams& model, const ModelError& e);

struct ScenarioConfig {
  std::string name;         ///< file stem, e.g. "spiral_disturbed_ts50"
  std::string description;  ///< free text from the file
  SimSettings sim;
  /// The vehicle as the controllers model it: the [plant] keys (full_model's M and G,
  /// gsta_known_inertia's M).
  control::VehicleParams model{};
  ModelError model_error{};
  /// The simulated (true) vehicle: apply_model_error(model, model_error), set by the loader.
  /// Equal to `model` when every factor is 1.
  control::VehicleParams plant{};
  PlantState initial{};
  /// [surface]: where the water ends (on by default: a disarmed, positively buoyant vehicle
  /// floats instead of rising for ever). The shipped scenarios start 1.2 m or more below it.
  FreeSurface surface{.enabled = true};
  DisturbanceConfig disturbance{};
  /// [measurement]: ideal (the default) or with sensor noise; make_measurement() builds it.
  MeasurementConfig measurement{};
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

/// Appends one "dotted.key=value" override per value in the TOML file `path` (tables flattened,
/// e.g. [gains] k1 = [...] gives "gains.k1=[...]"), for --set-file. False with `error` naming
/// the file on a missing or unparsable file; the keys themselves are checked by the loader.
bool overrides_from_file(const std::string& path, std::vector<std::string>& out,
                         std::string& error);

/// Parses "a,b,c" of controller names (see control::to_string(ControllerKind)); empty optional
/// plus `error` set on an unknown or duplicated name.
std::optional<std::vector<control::ControllerKind>> parse_controller_list(std::string_view list,
                                                                          std::string& error);

/// The resolved scenario as TOML with every key (file values, --set overrides and defaults), in
/// the file format: load_scenario_text(to_toml(c)) gives c back. Numbers are printed with the
/// fewest significant digits (15-17) that read back exactly.
std::string to_toml(const ScenarioConfig& c);

/// The config one controller run uses: scenario gains, the given kind, dt_s = Ts and the
/// scenario's `model` (the [plant] keys, before [model_error]) as the controller's model.
control::ControllerConfig controller_config(const ScenarioConfig& scenario,
                                            control::ControllerKind kind);

}  // namespace auv::sim
