#include "auv/sitl/can_case.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "auv/config/config_schema.hpp"
#include "auv/hal/text_file.hpp"
#include "auv/protocol/messages.hpp"

namespace auv::sitl {
namespace {

namespace can_node = sim::can_node;

constexpr std::string_view kNodePrefix = "node.";
constexpr std::string_view kFwPrefix = "fw.";

/// " (with --set node.a=1, node.b=2)", or "" without overrides.
std::string with_sets(std::string_view prefix, const std::vector<std::string>& overrides) {
  if (overrides.empty())
    return {};
  std::string out = " (with --set ";
  for (std::size_t i = 0; i < overrides.size(); ++i)
    out += (i == 0 ? "" : ", ") + std::string(prefix) + auv::config::printable(overrides[i]);
  return out + ")";
}

/// The file's text with the overrides applied (re-emitted TOML), for a parser that takes text.
bool overridden_text(const std::string& path, std::string_view prefix,
                     const std::vector<std::string>& overrides, std::string& text,
                     std::string& error) {
  if (!hal::read_text_file(path, text, error))
    return false;
  if (overrides.empty())
    return true;
  std::string out;
  std::string what;
  if (!auv::config::override_document(text, overrides, out, what)) {
    error = path + with_sets(prefix, overrides) + ": " + what;
    return false;
  }
  text = std::move(out);
  return true;
}

/// Reads `path`, applies the --set `overrides` (given without `prefix`) and parses the text with
/// `parse` into `out`. A parse error is prefixed with the path and the overrides; a read or
/// override error that does not start with the path gets `label` ("config: ") in front.
template <class Config, class Parse>
bool load_config_with(const std::string& path, std::string_view prefix, std::string_view label,
                      const std::vector<std::string>& overrides, Parse parse, Config& out,
                      std::string& error) {
  std::string text;
  if (!overridden_text(path, prefix, overrides, text, error)) {
    if (error.rfind(path, 0) != 0)
      error = std::string(label) + error;
    return false;
  }
  if (!parse(text, out, error)) {
    error = path + with_sets(prefix, overrides) + ": " + error;
    return false;
  }
  return true;
}

class SitlCanCaseRunner final : public sim::CanCaseRunner {
 public:
  std::string validate(const sim::CanCaseInput& in) const override {
    CanCaseSetup setup;
    std::string error;
    if (!load_can_case(in.scenario_path, in.fw_config_path, in.node_config_path, in.overrides,
                       setup, error))
      return error;
    // The one check run_one_process() makes that the readers cannot: one period for both.
    if (std::llround(setup.fw.loop.period_ms * 1e6) !=
        std::llround(setup.scenario.sim.sample_period_s * 1e9))
      return "fw.loop.period_ms = " + std::to_string(setup.fw.loop.period_ms) +
             " differs from the scenario's sim.sample_period_s = " +
             std::to_string(setup.scenario.sim.sample_period_s) +
             " (the firmware runs one step per scenario period: set both)";
    return {};
  }
  std::string run(const sim::CanCaseInput& in, sim::CanCaseMetrics& out) const override {
    CanCaseSetup setup;
    std::string error;
    if (!load_can_case(in.scenario_path, in.fw_config_path, in.node_config_path, in.overrides,
                       setup, error))
      return error;
    const CanEvaluation e = run_can_case(setup, can_node::CanRunOptions{});
    if (!e.run.ok)
      return e.run.error;
    out = case_metrics(e);
    return {};
  }
};

}  // namespace

SplitOverrides split_overrides(const std::vector<std::string>& all) {
  SplitOverrides s;
  for (const std::string& o : all) {
    if (o.rfind(kNodePrefix, 0) == 0)
      s.node.push_back(o.substr(kNodePrefix.size()));
    else if (o.rfind(kFwPrefix, 0) == 0)
      s.fw.push_back(o.substr(kFwPrefix.size()));
    else
      s.scenario.push_back(o);
  }
  return s;
}

bool load_node_config_with(const std::string& path, const std::vector<std::string>& overrides,
                           can_node::NodeConfig& out, std::string& error) {
  return load_config_with(path, kNodePrefix, "node config: ", overrides,
                          can_node::parse_node_config, out, error);
}

bool load_fw_config_with(const std::string& path, const std::vector<std::string>& overrides,
                         firmware::FirmwareConfig& out, std::string& error) {
  return load_config_with(path, kFwPrefix, "config: ", overrides, firmware::parse_config, out,
                          error);
}

bool load_can_case(const std::string& scenario_path, const std::string& fw_config_path,
                   const std::string& node_config_path, const std::vector<std::string>& overrides,
                   CanCaseSetup& out, std::string& error) {
  const SplitOverrides split = split_overrides(overrides);
  const sim::ScenarioLoad sl = sim::load_scenario_file(scenario_path, split.scenario);
  if (!sl.config) {
    error = sl.error;
    return false;
  }
  out.scenario = *sl.config;
  return load_fw_config_with(fw_config_path, split.fw, out.fw, error) &&
         load_node_config_with(node_config_path, split.node, out.node, error);
}

CanEvaluation evaluate_can_run(const CanCaseSetup& setup, can_node::CanRunResult run) {
  CanEvaluation e;
  e.run = std::move(run);
  const auto tracking = static_cast<std::uint8_t>(proto::VehicleMode::kTracking);
  for (const can_node::CanRunStep& st : e.run.steps)
    e.tracking_steps += st.firmware_mode == tracking ? 1 : 0;
  if (e.run.steps.empty())
    e.tracking_steps = e.run.tracking_mode_rows;  // streamed rows (RowRecorder): none kept
  const double start_s = std::isfinite(e.run.firmware_start_s) ? e.run.firmware_start_s
                                                               : setup.node.start_trajectory_at_s;
  e.direct =
      sim::run_direct_loop(sim::direct_loop_window(setup.scenario, start_s), setup.fw.controller);
  e.ratio = e.direct.ok ? e.run.position_rms_m / e.direct.metrics.position_rms_after_transient_m
                        : std::numeric_limits<double>::quiet_NaN();
  e.scores_differ = can_node::scores_differ(e.run, setup.scenario.sim.sample_period_s);
  return e;
}

CanEvaluation run_can_case(const CanCaseSetup& setup, const can_node::CanRunOptions& options) {
  FirmwareOutcome outcome;
  can_node::CanRunResult r =
      run_one_process(setup.scenario, setup.node, setup.fw, options, &outcome);
  if (!r.ok) {
    CanEvaluation e;
    e.run = std::move(r);
    return e;
  }
  CanEvaluation e = evaluate_can_run(setup, std::move(r));
  e.firmware = outcome;
  return e;
}

std::string score_text(const double rms_m, const std::size_t scored_rows,
                       const std::size_t tracking_rows, const double transient_s) {
  char buf[160];
  if (std::isfinite(rms_m)) {
    std::snprintf(buf, sizeof buf, "%.4f", rms_m);
    return buf;
  }
  if (tracking_rows == 0)
    return "n/a (the firmware never tracked)";
  if (scored_rows == 0) {
    std::snprintf(buf, sizeof buf,
                  "n/a (tracked %zu steps, none past the %.1f s transient the score skips)",
                  tracking_rows, transient_s);
    return buf;
  }
  return "n/a (a non-finite error)";
}

sim::CanCaseMetrics case_metrics(const CanEvaluation& e) {
  sim::CanCaseMetrics m;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  m.tracking_steps = e.tracking_steps;
  m.firmware_start_s = e.run.firmware_start_s;
  m.position_rms_m = e.run.position_rms_m;
  m.position_rms_scripted_m = e.run.position_rms_scripted_m;
  m.direct_position_rms_m = e.direct.ok ? e.direct.metrics.position_rms_after_transient_m : nan;
  m.ratio = e.ratio;
  m.position_max_m = e.run.position_max_m;
  m.estimate_position_rms_m = e.run.estimation.position_rms_m;
  m.nees_in_95_share = e.run.estimation.nees_in_bounds_share;
  m.failsafe = e.firmware.failsafe;
  m.failsafe_cause = failsafe_cause_text(e.firmware.failsafe_causes);
  m.refusals = e.firmware.commands_rejected;
  m.late_drops = e.firmware.late_drops;
  m.missed_steps = e.run.missed_steps;
  m.policy_triggers = e.firmware.policy_triggers;
  m.policy_first_s = e.firmware.policy_first_s >= 0.0 ? e.firmware.policy_first_s : nan;
  return m;
}

std::unique_ptr<sim::CanCaseRunner> make_can_case_runner() {
  return std::make_unique<SitlCanCaseRunner>();
}

}  // namespace auv::sitl
