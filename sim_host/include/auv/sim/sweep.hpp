// Parameter sweeps and Monte Carlo samples over scenario keys (`auv-sim sweep`, docs/simulator.md
// "Sweeps"). A sweep spec (TOML) names a base scenario, the controllers and either a grid (the
// cross product of per-key value lists) or a random sample (N cases, per key a uniform range or
// a list to draw from, a seed). Every case is the base scenario with its overrides applied by the
// scenario loader itself (load_scenario_text), so a case is exactly `auv-sim run BASE --set ...`.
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

struct SweepSpec {
  std::string path;           ///< the spec file
  std::string name;           ///< its stem
  std::string scenario_path;  ///< base scenario, resolved against the spec's folder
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
/// keys, then sim.controllers = the spec's controllers.
std::vector<std::string> sweep_case_overrides(const SweepSpec& spec, const SweepCase& c);

/// Loads the base scenario with each case's overrides (every case when `only` is empty, else only
/// that one). Empty string or the first error, e.g. "case 3 (gains.tde_delay_s=0.01): <loader
/// message naming the key>".
std::string validate_sweep_cases(const SweepSpec& spec, std::optional<std::size_t> only);

struct SweepOptions {
  std::string out_dir;
  unsigned jobs = 1;
  std::optional<std::size_t> only_case;  ///< --case K: run K alone, do not touch results.csv
  bool progress = true;                  ///< progress lines on stderr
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
