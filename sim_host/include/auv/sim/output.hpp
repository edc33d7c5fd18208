// Writers of a results folder: timeseries.csv, metrics.json, metrics.md. Numbers are printed
// with fixed printf formats in the C locale, so equal runs give byte-identical files.
// Each writer returns an empty string on success or an error naming the file.
#pragma once

#include <string>
#include <vector>

#include "auv/sim/feasibility.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim {

/// A JSON number: %.9g, "null" for NaN and inf.
std::string json_num(double v);
/// A CSV number: %.9g, "nan" for NaN and inf (so every platform prints the same bytes).
std::string csv_num(double v);

/// Columns: t_s, ref_{x,y,z,yaw}, then per controller <name>_{x,y,z,yaw,u,v,w,r},
/// <name>_e_{x,y,z,yaw}, <name>_sigma_{x,y,z,yaw}, <name>_f_{u,v,w,r}, <name>_tde_{u,v,w,r}.
/// Numbers as csv_num().
std::string write_timeseries_csv(const std::string& path, const ScenarioConfig& scenario,
                                 const ScenarioRun& run);
/// `feasibility` (may be null): the reference's thrust shares, written as the "feasibility"
/// object (JSON) and a table (Markdown).
std::string write_metrics_json(const std::string& path, const ScenarioConfig& scenario,
                               const std::vector<ControllerMetrics>& metrics,
                               const FeasibilityReport* feasibility = nullptr);
std::string write_metrics_md(const std::string& path, const ScenarioConfig& scenario,
                             const std::vector<ControllerMetrics>& metrics,
                             const FeasibilityReport* feasibility = nullptr);

/// Everything a results folder holds except plots: the three files above and scenario.toml (the
/// resolved scenario, see to_toml()). Creates `dir` (and parents).
std::string write_results(const std::string& dir, const ScenarioConfig& scenario,
                          const ScenarioRun& run, const std::vector<ControllerMetrics>& metrics,
                          const FeasibilityReport* feasibility = nullptr);

}  // namespace auv::sim
