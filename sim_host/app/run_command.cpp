#include "run_command.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "auv/sim/feasibility.hpp"
#include "auv/sim/measurement.hpp"
#include "auv/sim/output.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sim/vehicle_thrusters.hpp"
#include "auv/vehicle/description.hpp"

extern char** environ;

namespace auv::sim::app {

namespace {

struct RunOptions {
  std::string scenario;
  std::string out_dir;
  std::vector<std::string> set_files;
  std::vector<std::string> sets;
  std::string controllers;
  std::string fw_config = AUV_VEHICLE_DEFAULT_CONFIG;
  bool no_plots = false;
  std::string python;
};

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && v[0] != '\0') ? std::string(v) : std::string(fallback);
}

/// Runs `python plot_script dir`; returns an empty string or a message saying what is missing.
std::string run_plots(const std::string& python, const std::string& dir) {
  const std::string script = env_or("AUV_SIM_PLOT_SCRIPT", AUV_SIM_PLOT_SCRIPT);
  std::vector<std::string> args = {python, script, dir};
  std::vector<char*> argv;
  argv.reserve(args.size() + 1U);
  for (std::string& a : args) {
    argv.push_back(a.data());
  }
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ);
  if (rc != 0) {
    return "cannot start '" + python + "' (" + std::strerror(rc) +
           "): install python3 and python3-matplotlib, pass --python PATH, or use --no-plots";
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      return std::string("waitpid failed: ") + std::strerror(errno);
    }
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    return {};
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
    return "'" + python + "' not found: install python3, pass --python PATH, or use --no-plots";
  }
  return "plot script " + script + " failed (exit status " +
         std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
         "); see its message above, or use --no-plots";
}

/// The scenario overrides of --set-file (in order), --set and --controllers; false, with the
/// error printed, when a file or the controller list is bad.
bool collect_overrides(const RunOptions& opt, std::vector<std::string>& overrides) {
  for (const std::string& file : opt.set_files) {
    std::string err;
    if (!overrides_from_file(file, overrides, err)) {
      std::fprintf(stderr, "auv-sim run: --set-file %s\n", err.c_str());
      return false;
    }
  }
  overrides.insert(overrides.end(), opt.sets.begin(), opt.sets.end());
  if (!opt.controllers.empty()) {
    std::string err;
    const auto kinds = parse_controller_list(opt.controllers, err);
    if (!kinds) {
      std::fprintf(stderr, "auv-sim run: --controllers: %s\n", err.c_str());
      return false;
    }
    std::string list = "[";
    for (std::size_t i = 0; i < kinds->size(); ++i) {
      list += (i == 0 ? "\"" : ", \"") + std::string(control::to_string((*kinds)[i])) + "\"";
    }
    overrides.push_back("sim.controllers=" + list + "]");
  }
  return true;
}

/// Writes dir/timing.json (host wall-clock time per controller run, kept apart from the
/// deterministic files) and prints the run's summary lines; 1 with the error printed when the
/// file cannot be written, else 0.
int write_timing_and_summary(const std::string& dir, const ScenarioConfig& cfg,
                             const ScenarioRun& result,
                             const std::vector<ControllerMetrics>& metrics,
                             const FeasibilityReport& feasibility) {
  // Wall-clock figures vary run to run, so they live apart from the deterministic files.
  const std::string timing_path = dir + "/timing.json";
  std::FILE* tf = std::fopen(timing_path.c_str(), "wb");
  if (tf == nullptr) {
    std::fprintf(stderr, "auv-sim run: %s: cannot open for writing\n", timing_path.c_str());
    return 1;
  }
  std::fputs(
      "{\n  \"note\": \"host wall-clock time per controller run; not deterministic\",\n"
      "  \"controllers\": [\n",
      tf);
  std::printf("%s: %zu samples, Ts = %g s, %g s simulated\n", cfg.name.c_str(),
              result.time_s.size(), cfg.sim.sample_period_s, cfg.sim.duration_s);
  std::printf("  %s\n", feasibility_human_line(feasibility).c_str());
  if (const std::string w = feasibility_warning(feasibility); !w.empty()) {
    std::printf("%s\n", w.c_str());
  }
  for (std::size_t i = 0; i < result.runs.size(); ++i) {
    const ControllerRun& r = result.runs[i];
    const ControllerMetrics& m = metrics[i];
    const double rtf = r.wall_time_s > 0.0 ? cfg.sim.duration_s / r.wall_time_s : 0.0;
    std::fprintf(tf,
                 "    {\"name\": \"%s\", \"wall_time_s\": %.6f, \"real_time_factor\": %.1f, "
                 "\"rk4_steps\": %llu}%s\n",
                 std::string(control::to_string(r.kind)).c_str(), r.wall_time_s, rtf,
                 static_cast<unsigned long long>(r.inner_steps),
                 i + 1 < result.runs.size() ? "," : "");
    std::printf("  %-13s position RMS after %g s: %.4g m%s  (%.3f s wall, %.0fx real time)\n",
                std::string(control::to_string(r.kind)).c_str(), cfg.sim.transient_s,
                m.position_rms_after_transient_m, m.diverged ? "  DIVERGED" : "", r.wall_time_s,
                rtf);
  }
  std::fputs("  ]\n}\n", tf);
  if (std::fclose(tf) != 0) {
    std::fprintf(stderr, "auv-sim run: %s: write error\n", timing_path.c_str());
    return 1;
  }
  return 0;
}

int run(const RunOptions& opt) {
  std::vector<std::string> overrides;
  if (!collect_overrides(opt, overrides)) {
    return 2;
  }
  const ScenarioLoad load = load_scenario_file(opt.scenario, overrides);
  if (!load.config) {
    std::fprintf(stderr, "auv-sim run: %s\n", load.error.c_str());
    return 2;
  }
  const ScenarioConfig& cfg = *load.config;
  const std::string dir = opt.out_dir.empty() ? "results/" + cfg.name : opt.out_dir;
  vehicle::VehicleDescription description;
  std::string fw_error;
  if (!vehicle::load_vehicle_description(opt.fw_config, description, fw_error)) {
    std::fprintf(stderr, "auv-sim run: --fw-config %s: %s\n", opt.fw_config.c_str(),
                 fw_error.c_str());
    return 2;
  }
  // The direct loop has no thrusters; the feasibility says what tracking this reference exactly
  // would ask of the vehicle's thrusters (the [[thrusters]] of the vehicle description).
  const FeasibilityReport feasibility =
      analyse_feasibility(cfg, thruster_set(description, opt.fw_config), 0.0);

  const std::unique_ptr<MeasurementModel> measurement = make_measurement(cfg.measurement);
  const ScenarioRun result = run_scenario(cfg, *measurement);
  const std::vector<ControllerMetrics> metrics = compute_metrics(cfg, result);
  if (const std::string err = write_results(dir, cfg, result, metrics, &feasibility);
      !err.empty()) {
    std::fprintf(stderr, "auv-sim run: %s\n", err.c_str());
    return 1;
  }

  if (write_timing_and_summary(dir, cfg, result, metrics, feasibility) != 0) {
    return 1;
  }
  if (!opt.no_plots) {
    if (const std::string err = run_plots(opt.python, dir); !err.empty()) {
      std::fprintf(stderr, "auv-sim run: plots: %s\n", err.c_str());
      return 1;
    }
  }
  std::printf("wrote %s/\n", dir.c_str());
  return 0;
}

}  // namespace

void add_run_command(CLI::App& app, int* exit_code) {
  auto opt = std::make_shared<RunOptions>();
  opt->python = env_or("AUV_SIM_PYTHON", AUV_SIM_PYTHON);
  CLI::App* cmd = app.add_subcommand(
      "run", "Run a scenario in lock-step for each controller and write a results folder");
  cmd->add_option("scenario", opt->scenario,
                  "Scenario file (TOML), e.g. sim_host/scenarios/spiral_disturbed_ts50.toml")
      ->required();
  cmd->add_option("--out", opt->out_dir, "Results folder (default results/<scenario-name>)");
  cmd->add_option("--set", opt->sets,
                  "Override a scenario key, e.g. --set gains.mu1=1.5 --set plant.i_r_kgm2=90 "
                  "(repeatable; value in TOML syntax)")
      ->allow_extra_args(false);
  cmd->add_option("--set-file", opt->set_files,
                  "Override scenario keys from a TOML fragment, e.g. the [gains] table that "
                  "`auv-gains design` writes (repeatable; applied before --set)");
  cmd->add_option(
      "--controllers", opt->controllers,
      "Comma-separated controllers: full_model, nominal_gsta (eq 35 with Mbar, the paper's), "
      "gsta_tde, pid, gsta_known_inertia (eq 35 with the model's M)");
  cmd->add_option("--fw-config", opt->fw_config,
                  "auv-fw config whose vehicle description ([vehicle], [[thrusters]]) the "
                  "reference feasibility uses (the direct loop itself has no thrusters)")
      ->capture_default_str();
  cmd->add_flag("--no-plots", opt->no_plots, "Skip the PNG plots (no python3 needed)");
  cmd->add_option("--python", opt->python,
                  "Python interpreter with matplotlib for the plots (env AUV_SIM_PYTHON)");
  cmd->callback([opt, exit_code]() { *exit_code = run(*opt); });
}

}  // namespace auv::sim::app
