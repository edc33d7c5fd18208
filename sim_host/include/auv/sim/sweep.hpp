// Parameter sweeps and Monte Carlo samples over scenario keys (`auv-sim sweep`, docs/simulator.md
// "Sweeps"). A sweep spec (TOML) names a base scenario, the controllers and either a grid (the
// cross product of per-key value lists) or a random sample (N cases, per key a uniform range or
// a list to draw from, a seed). Every case is the base scenario with its overrides applied by the
// scenario loader itself (load_scenario_text), so a case is exactly `auv-sim run BASE --set ...`.
// With runner = "can" a case is instead `auv-sim can BASE --fw-config F --node-config N --set ...`
// once per law (node.* and fw.* keys too), run by a CanCaseRunner that sitl/ injects.
// Results: DIR/cases/K.json per case (written to a temp file and renamed: a file that exists is
// complete) and DIR/results.csv, one row per case and controller. Host-only code.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "auv/control/controller.hpp"

namespace auv::sim {

/// Most cases one spec may expand to (a grid's product, a sample's `cases`).
inline constexpr std::size_t kMaxSweepCases = 1'000'000;

/// One swept key. Grid: `values` (TOML value text, as for --set). Random: either `values` (one
/// drawn uniformly per case) or the uniform range [min, max]; a range whose min and max are both
/// TOML integers is an integer range (e.g. a noise seed): a whole number in [min, max].
struct SweepAxis {
  std::string key;
  std::vector<std::string> values;
  bool is_range = false;
  bool is_integer = false;  ///< an integer range: int_min..int_max, both included
  double min = 0.0;
  double max = 0.0;
  std::int64_t int_min = 0;
  std::int64_t int_max = 0;
};

enum class SweepMode { kGrid, kRandom };

/// How each case runs: the direct lock-step loop (sim_host's own runner, every controller of
/// the spec in one scenario run), or the firmware over CAN in one process, lock-step (a
/// CanCaseRunner that sitl/ provides: sim_host never links the firmware).
enum class SweepRunner { kDirect, kCan };

/// One case of a CAN sweep for one law, as the sweep hands it to the CanCaseRunner: the base
/// scenario and the two config files, and the case's assignments in the order they apply, each
/// "scenario.key=v" (no prefix), "node.<table>.<key>=v" (the node config) or
/// "fw.<table>.<key>=v" (the firmware config), as `auv-sim can --set` takes them; the law is
/// the last one, fw.controller.kind.
struct CanCaseInput {
  std::string scenario_path;
  std::string fw_config_path;
  std::string node_config_path;
  std::vector<std::string> overrides;
};

/// What one CAN case measured (one row of results.csv; docs/simulator.md "Sweeps" names the
/// columns). Scores are from the firmware's own trajectory start (docs/firmware.md, "What
/// auv-sim can prints"); NaN where nothing was measured.
struct CanCaseMetrics {
  std::size_t tracking_steps = 0;        ///< steps in ControllerStatus mode kTracking
  double firmware_start_s = 0.0;         ///< simulation time the firmware started the trajectory
  double position_rms_m = 0.0;           ///< against the reference the firmware tracked
  double position_rms_scripted_m = 0.0;  ///< against the reference started at the scripted instant
  double direct_position_rms_m = 0.0;    ///< direct loop, same law and trajectory-time window
  double ratio = 0.0;                    ///< position_rms_m / direct_position_rms_m
  double position_max_m = 0.0;
  double estimate_position_rms_m = 0.0;
  double nees_in_95_share = 0.0;  ///< the 8-dof NEES inside its two-sided 95 % bounds
  bool failsafe = false;
  std::string failsafe_cause;    ///< "sensor", "non_finite+sensor", ... ("" when none)
  std::uint64_t refusals = 0;    ///< commands the firmware refused
  std::uint64_t late_drops = 0;  ///< measurements the navigation filter dropped for age
  std::uint64_t missed_steps = 0;
  /// The navigation uncertainty policy ([failsafe] uncertainty_policy): times it acted, and the
  /// simulation time it first did (NaN: never). A held or slowed run's RMS scores the policy.
  std::uint64_t policy_triggers = 0;
  double policy_first_s = 0.0;
};

/// Runs CAN cases for the sweep; sitl/ implements it (it links the firmware) and the auv-sim
/// executable hands it to the sweep command. Both calls must be safe from several threads at
/// once and deterministic: the same input gives the same metrics whatever else runs.
class CanCaseRunner {
 public:
  virtual ~CanCaseRunner() = default;
  /// Loads the three files with the overrides; empty or the error naming the file and key.
  virtual std::string validate(const CanCaseInput& in) const = 0;
  /// Runs the case; empty or the error.
  virtual std::string run(const CanCaseInput& in, CanCaseMetrics& out) const = 0;
};

struct SweepSpec {
  std::string path;           ///< the spec file
  std::string name;           ///< its stem
  std::string scenario_path;  ///< base scenario, resolved against the spec's folder
  /// runner = "can": every case through the firmware over CAN; fw_config and node_config are
  /// the base files (resolved against the spec's folder), and keys may name node.* and fw.*.
  SweepRunner runner = SweepRunner::kDirect;
  std::string fw_config_path;
  std::string node_config_path;
  std::vector<control::ControllerKind> controllers;
  std::vector<std::string> fixed_overrides;  ///< [set]: "key=value" applied to every case first
  SweepMode mode = SweepMode::kGrid;
  std::vector<SweepAxis> axes;  ///< in the spec's (sorted) key order
  /// [tie]: {key, axis index}: `key` is set to that axis's value in every case (e.g. h = Ts, or
  /// damping error = mass error), in the spec's (sorted) key order.
  std::vector<std::pair<std::string, std::size_t>> ties;
  std::size_t random_cases = 0;  ///< random: N
  std::uint64_t seed = 0;        ///< random: the seed
};

/// One case: its index (0..N-1) and one TOML value text per axis, in axis order.
struct SweepCase {
  std::size_t index = 0;
  std::vector<std::string> values;
};

/// Parses and checks a spec file. False with `error` naming the file and the key on any problem
/// (the swept keys themselves are checked by validate_sweep_cases through the scenario loader).
bool load_sweep_spec(const std::string& path, SweepSpec& spec, std::string& error);

/// Number of cases the spec expands to.
std::size_t sweep_case_count(const SweepSpec& spec);

/// Case `index` (< sweep_case_count). Grid: mixed-radix over the axes, the last axis fastest.
/// Random: drawn from a std::mt19937_64 seeded by std::seed_seq{seed_lo, seed_hi, index}, so a
/// case depends only on (seed, index), never on N or on the thread that runs it; a range gives
/// min + (max - min) * u with u = the top 53 bits / 2^53, an integer range min + draw mod
/// (max - min + 1), a list a uniform choice.
SweepCase sweep_case(const SweepSpec& spec, std::size_t index);

/// The overrides of a case, in the order the loader applies them: [set], the axes, the [tie]
/// keys, then sim.controllers = the spec's controllers (direct runner only).
std::vector<std::string> sweep_case_overrides(const SweepSpec& spec, const SweepCase& c);

/// The CAN runner's input for case `c` and law `law` (runner = "can").
CanCaseInput can_case_input(const SweepSpec& spec, const SweepCase& c, control::ControllerKind law);

/// Loads the base scenario with each case's overrides (every case when `only` is empty, else only
/// that one). Empty string or the first error, e.g. "case 3 (gains.tde_delay_s=0.01): <loader
/// message naming the key>".
/// runner = "can" needs `can` (else an error saying this auv-sim has no CAN runner).
std::string validate_sweep_cases(const SweepSpec& spec, std::optional<std::size_t> only,
                                 const CanCaseRunner* can = nullptr);

struct SweepOptions {
  std::string out_dir;
  unsigned jobs = 1;
  std::optional<std::size_t> only_case;  ///< --case K: run K alone, do not touch results.csv
  bool progress = true;                  ///< progress lines on stderr
  const CanCaseRunner* can = nullptr;    ///< runner = "can": sitl's runner (not owned)
};

struct SweepSummary {
  std::size_t total = 0;    ///< cases in the spec
  std::size_t skipped = 0;  ///< already complete in DIR/cases at start (not rerun)
  std::size_t ran = 0;      ///< run by this invocation
  double wall_s = 0.0;
};

/// Runs the sweep. Returns an empty string or the error (I/O, a case JSON of another spec, a run
/// that threw); `summary` is filled either way. Precondition: validate_sweep_cases() passed.
std::string run_sweep(const SweepSpec& spec, const SweepOptions& opt, SweepSummary& summary);

/// The header of results.csv for this spec.
std::string sweep_csv_header(const SweepSpec& spec);

}  // namespace auv::sim
