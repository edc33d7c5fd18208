#include "auv/sitl/can_command.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "auv/firmware/core/config.hpp"
#include "auv/firmware/estimation/fusion_horizon.hpp"
#include "auv/hal/stop_signal.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/feasibility.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sim/vehicle_thrusters.hpp"
#include "auv/sitl/can_case.hpp"
#include "auv/sitl/one_process_run.hpp"

namespace auv::sitl {
namespace {

namespace can_node = sim::can_node;
using sim::DirectLoopResult;
using sim::FeasibilityReport;

struct CanOptions {
  std::string scenario;
  std::vector<std::string> overrides;
  std::string fw_config = AUV_FW_DEFAULT_CONFIG;
  std::string node_config = AUV_SIM_CAN_DEFAULT_NODE_CONFIG;
  std::string interface = "virtual";
  bool realtime = false;
  bool bench = false;  ///< run until SIGINT/SIGTERM (two-process only)
  double clock_offset_s = 0.0;
  /// empty: results/<scenario-name>_can (one process), results/<scenario-name>_<interface>
  /// (two processes), so a bench run never overwrites the quick start's results
  std::string out_dir;
  std::string log_path;
};

/// v with `digits` decimals; "nan" for any NaN (printf may print "-nan").
std::string fixed(double v, int digits) {
  if (std::isnan(v))
    return "nan";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string f4(double v) {
  return fixed(v, 4);
}

/// An RMS or maximum with 4 decimals, "n/a" when there was nothing to measure (never "nan").
std::string rms4(double v) {
  return std::isnan(v) ? std::string("n/a") : fixed(v, 4);
}

void print_estimation(const can_node::EstimationMetrics& m, bool one_process) {
  static constexpr const char* kNames[8] = {"x_m",   "y_m",   "z_m",   "psi_rad",
                                            "u_m_s", "v_m_s", "w_m_s", "r_rad_s"};
  if (!one_process) {
    std::printf(
        "estimate: not on the wire in a two-process run (can_steps.csv has the truth only)\n");
  }
  // Two processes: no estimate to score, so "n/a" rather than a NaN RMS.
  const auto rms = [one_process](double v) { return one_process ? rms4(v) : std::string("n/a"); };
  std::printf("estimate_samples: %zu\n", m.samples);
  for (std::size_t i = 0; i < 8; ++i)
    std::printf("estimate_rms_%s: %s\n", kNames[i], rms(m.rms[i]).c_str());
  std::printf("estimate_position_rms_m: %s\n", rms(m.position_rms_m).c_str());
  std::printf("estimate_velocity_rms_m_s: %s\n", rms(m.velocity_rms_m_s).c_str());
  const char* covariance = "n/a";
  if (m.nees_samples > 0)
    covariance = "yes";
  else if (one_process)
    covariance = "no (this estimator gives none: no NEES)";
  std::printf("estimate_covariance: %s\n", covariance);
  std::printf("estimate_nees_mean: %s\n", f4(m.nees_mean).c_str());
  std::printf("estimate_nees_in_95_share: %s\n", f4(m.nees_in_bounds_share).c_str());
  std::printf("estimate_position_nees_in_95_share: %s\n",
              f4(m.position_nees_in_bounds_share).c_str());
  std::printf("estimate_velocity_nees_in_95_share: %s\n",
              f4(m.velocity_nees_in_bounds_share).c_str());
}

/// WARNING lines for each simulated sensor older on arrival than the firmware config declares
/// ([time.<sensor>] max_latency_ms + window_ms / 2): the fusion horizon follows the declared
/// ages, so the navigation filter drops what is older than its horizon (and says so after the
/// run). Empty when the firmware's declarations cover the node's sensors.
std::string sensor_age_warnings(const can_node::NodeConfig& node,
                                const firmware::FirmwareConfig& fw) {
  const std::array<double, firmware::kSensorCount> node_age_ms{
      node.dvl.latency_ms + 0.5 * node.dvl_ping_ms, node.position.latency_ms, node.depth.latency_ms,
      node.ahrs.latency_ms};
  std::string out;
  for (std::size_t i = 0; i < firmware::kSensorCount; ++i) {
    const double declared = firmware::worst_age_ms(fw.time.stamp[i]);
    if (node_age_ms[i] > declared) {
      const std::string name(firmware::to_string(static_cast<firmware::SensorId>(i)));
      char line[320];
      std::snprintf(line, sizeof line,
                    "WARNING: the node config's %s samples are %g ms old on arrival, the "
                    "firmware config declares at most %g ms ([time.%s] max_latency_ms + "
                    "window_ms / 2; fusion horizon %g ms)\n",
                    name.c_str(), node_age_ms[i], declared, name.c_str(),
                    fw.sensors.nav.fusion_delay_ms);
      out += line;
    }
  }
  return out;
}

/// 2 with the error printed when the options contradict each other (a bench, real time or a
/// clock offset on the one-process virtual bus), else 0.
int refuse_contradicting_options(const CanOptions& o, bool two_process) {
  if (o.bench && !two_process) {
    std::fprintf(stderr,
                 "auv-sim can: --bench needs a SocketCAN interface (--can vcan0): the "
                 "one-process run is lock-step and ends with its scenario\n");
    return 2;
  }
  if (o.realtime && o.interface == "virtual") {
    std::fprintf(stderr, "auv-sim can: --realtime needs a SocketCAN interface (--can vcan0)\n");
    return 2;
  }
  if (o.clock_offset_s != 0.0 && !o.realtime) {
    std::fprintf(stderr,
                 "auv-sim can: --clock-offset-s needs --realtime (in lock-step the simulator "
                 "owns time)\n");
    return 2;
  }
  return 0;
}

/// The run's first summary lines (mode, steps, frames, trajectory start, the tracking scores);
/// returns the position RMS text (a score, or why there is none).
std::string print_run_scores(const CanOptions& o, const CanEvaluation& ev,
                             const sim::ScenarioConfig& scenario, const can_node::NodeConfig& node,
                             double transient_s) {
  const can_node::CanRunResult& r = ev.run;
  std::printf("scenario: %s\n", scenario.name.c_str());
  std::printf("mode: %s, %s%s\n",
              o.interface == "virtual" ? "one process (virtual bus)" : o.interface.c_str(),
              o.realtime ? "real time" : "lock-step", o.bench ? ", bench (until stopped)" : "");
  if (r.stopped_by_signal)
    std::printf("stopped: by %s after %.3f s simulated\n",
                hal::stop_signal() == SIGTERM ? "SIGTERM" : "SIGINT", r.last_row_s);
  std::printf("steps: %zu\n", r.rows);
  std::printf("missed_steps: %llu\n", static_cast<unsigned long long>(r.missed_steps));
  std::printf("frames_sent: %llu\n", static_cast<unsigned long long>(r.frames_sent));
  std::printf("setpoint_frames: %llu\n", static_cast<unsigned long long>(r.setpoint_frames));
  // The scores are measured against the reference the firmware tracked, from its own start.
  std::printf("trajectory_start_s: %s (firmware; scripted %s)\n",
              fixed(r.firmware_start_s, 3).c_str(), fixed(r.scripted_start_s, 3).c_str());
  const std::string rms =
      score_text(r.position_rms_m, r.scored_rows, ev.tracking_steps, transient_s);
  std::printf("position_rms_m: %s\n", rms.c_str());
  std::printf("position_rms_scripted_start_m: %s\n",
              node.start_trajectory_at_s < 0.0
                  ? "n/a (no scripted start: node config topside.start_trajectory_at_s < 0)"
                  : score_text(r.position_rms_scripted_m, 1, 1, transient_s).c_str());
  std::printf("position_max_m: %s\n", rms4(r.position_max_m).c_str());
  std::printf("position_rms_disturbed_m: %s\n", rms4(r.position_rms_disturbed_m).c_str());
  std::printf("position_max_disturbed_m: %s\n", rms4(r.position_max_disturbed_m).c_str());
  std::printf("yaw_rms_rad: %s\n", rms4(r.yaw_rms_rad).c_str());
  return rms;
}

/// The direct-loop comparison lines: the firmware's law in the direct lock-step loop on the true
/// state, and the CAN run's ratio to it (or why there is none).
void print_direct_comparison(const CanEvaluation& ev, const firmware::FirmwareConfig& fw,
                             const std::string& rms) {
  const can_node::CanRunResult& r = ev.run;
  // What the sensors and the CAN path cost: the same scenario and the firmware's controller
  // (kind, gains, Ts, h, Delta, model) in the direct lock-step loop, full true state every period.
  // Over the same trajectory-time window as the CAN run's score (sim::direct_loop_window).
  const DirectLoopResult& direct = ev.direct;
  const std::string law(control::to_string(fw.controller.kind));
  if (direct.ok && std::isfinite(r.position_rms_m)) {
    const double d = direct.metrics.position_rms_after_transient_m;
    const double ratio = ev.ratio;
    std::printf("direct_loop_controller: %s\n", law.c_str());
    std::printf("direct_loop_position_rms_m: %s\n", f4(d).c_str());
    std::printf("direct_loop_position_rms_disturbed_m: %s\n",
                f4(direct.metrics.position_rms_after_disturbance_m).c_str());
    std::printf("can_over_direct_ratio: %s\n", fixed(ratio, 2).c_str());
    std::printf(
        "Through the firmware over CAN %s tracks to %.4f m RMS, %.1f times the %.4f m of the "
        "direct loop (same scenario and controller settings, true state every period): the "
        "difference is what the sensors, the CAN path and the thrusters cost.\n",
        law.c_str(), r.position_rms_m, ratio, d);
    // A law that tracks below what the navigation resolves cannot be within 2x of a loop that
    // has the true state (docs/firmware.md, "Every law over CAN"): say so, with this run's numbers.
    const double est_m = r.estimation.position_rms_m;
    if (ratio > 2.0 && est_m > 2.0 * d && r.position_rms_m >= est_m) {
      std::printf(
          "note: %s follows its navigation estimate (truth error %.4f m >= estimate error %.4f m "
          "RMS), whose error alone is over twice the direct loop's %.4f m (true state): with "
          "these sensors it cannot be within 2x of it (docs/firmware.md, \"Every law over "
          "CAN\")\n",
          law.c_str(), r.position_rms_m, est_m, d);
    }
  } else if (direct.ok) {
    std::printf("direct_loop_controller: %s\n", law.c_str());
    std::printf("direct_loop_position_rms_m: %s\n",
                f4(direct.metrics.position_rms_after_transient_m).c_str());
    std::printf("can_over_direct_ratio: n/a\n");
    std::printf("Through the firmware over CAN %s has no score: %s.\n", law.c_str(), rms.c_str());
  } else {
    std::printf("direct_loop_position_rms_m: nan\n");
    std::printf("can_over_direct_ratio: nan\n");
    std::printf("direct loop not run: %s\n", direct.error.c_str());
  }
}

/// The time-sync lines: the follower's counters and offset error, or why it was not followed.
void print_time_sync(const can_node::CanRunResult& r, bool realtime) {
  const can_node::TimeSyncReport& ts = r.time_sync;
  if (ts.following) {
    const proto::TimeSyncFollowerCounters& c = r.time_sync_counters;
    std::printf(
        "time_sync: received %llu measurements %llu accepted %llu outliers %llu relocks %llu\n",
        static_cast<unsigned long long>(c.received),
        static_cast<unsigned long long>(c.measurements),
        static_cast<unsigned long long>(c.accepted), static_cast<unsigned long long>(c.outliers),
        static_cast<unsigned long long>(c.relocks));
    std::printf("time_sync_synchronized: %s\n", ts.synchronized ? "yes" : "no");
    std::printf("time_sync_offset_ms: %.3f (true %.3f)\n", static_cast<double>(ts.offset_ns) * 1e-6,
                static_cast<double>(ts.true_offset_ns) * 1e-6);
    std::printf("time_sync_error_us: last %.1f max %.1f over %llu locked TimeSyncs\n",
                static_cast<double>(ts.offset_ns - ts.true_offset_ns) * 1e-3,
                static_cast<double>(ts.max_abs_error_ns) * 1e-3,
                static_cast<unsigned long long>(ts.locked_time_syncs));
    std::printf("unsynchronized_samples: %llu\n",
                static_cast<unsigned long long>(r.unsynchronized_samples));
  } else {
    std::printf("time_sync: not followed (%s)\n", realtime
                                                      ? "node config time.follow_time_sync = false"
                                                      : "lock-step: Sync is the time reference");
  }
}

/// The CAN run's options from the command line's; two processes: rows streamed to csv_path, the
/// stop handler installed (a --bench run ends at a step boundary on Ctrl-C or SIGTERM).
can_node::CanRunOptions run_options(const CanOptions& o, bool two_process, const std::string& csv) {
  can_node::CanRunOptions ro;
  ro.interface = o.interface;
  ro.realtime = o.realtime;
  ro.clock_offset_s = o.clock_offset_s;
  ro.log_path = o.log_path.empty() ? o.out_dir + "/traffic.log" : o.log_path;
  // Two processes: the rows are streamed to the CSV as they come (none kept: memory stays flat
  // on a bench run of hours); Ctrl-C or SIGTERM ends a --bench run at a step boundary, and the
  // summary and the CSV are written as at a scenario's end.
  if (two_process) {
    ro.csv_path = csv;
    ro.until_stopped = o.bench;
    hal::install_stop_handler();
    if (o.bench)
      std::fprintf(stderr, "auv-sim can: bench plant on %s until Ctrl-C or SIGTERM; writing %s\n",
                   o.interface.c_str(), o.out_dir.c_str());
  }
  return ro;
}

/// Runs the case (two processes: against auv-fw on the interface, then evaluated over what ran;
/// one process: auv-fw and the node on the virtual bus). run_setup is the setup the comparisons
/// use: the scenario's duration cut to the run's own length for a two-process run.
CanEvaluation run_case(const CanCaseSetup& setup, const can_node::CanRunOptions& ro,
                       bool two_process, CanCaseSetup& run_setup) {
  const sim::ScenarioConfig* scenario = &setup.scenario;
  const can_node::NodeConfig& node = setup.node;
  const firmware::FirmwareConfig& fw = setup.fw;
  run_setup = setup;
  can_node::CanRunResult raw = two_process
                                   ? can_node::run_socketcan(*scenario, node, fw.allocation, ro)
                                   : can_node::CanRunResult{};
  if (two_process && raw.ok) {
    // What ran, not what the scenario file said: the comparisons below (direct loop, reference
    // feasibility) cover the run's own length, at most kMaxDurationS.
    const double ran_s = std::max(raw.last_row_s, scenario->sim.sample_period_s);
    run_setup.scenario.sim.duration_s = std::min(ran_s, sim::kMaxDurationS);
  }
  return two_process ? evaluate_can_run(run_setup, std::move(raw)) : run_can_case(setup, ro);
}

/// Prints tracking_steps; 1 (with the error printed) when the scripted topside started the
/// trajectory but the firmware never tracked it (the run measured nothing), else 1 on missed
/// steps and 0.
int tracking_verdict(const CanEvaluation& ev, const can_node::NodeConfig& node, double duration_s) {
  const can_node::CanRunResult& r = ev.run;
  // A run whose scripted topside started the trajectory but whose firmware never tracked it
  // measured nothing: a failure, not a result (auv-fw's refusals say why).
  const std::size_t tracking_steps = ev.tracking_steps;
  std::printf("tracking_steps: %zu\n", tracking_steps);
  const bool start_commanded = node.arm_at_s >= 0.0 && node.start_trajectory_at_s >= 0.0 &&
                               node.start_trajectory_at_s < duration_s;
  if (start_commanded && tracking_steps == 0) {
    std::fprintf(stderr,
                 "auv-sim can: the firmware never tracked the trajectory (armed at %.2f s and "
                 "started at %.2f s by the scripted topside): its RMS measures nothing; see "
                 "auv-fw's refusals and failsafe causes\n",
                 node.arm_at_s, node.start_trajectory_at_s);
    return 1;
  }
  return r.missed_steps == 0 ? 0 : 1;
}

int run_can(CanOptions o) {
  // --set node.* and fw.* go to the node and auv-fw configs, the rest to the scenario; each
  // through its own schema-checked reader (can_case.hpp).
  CanCaseSetup setup;
  std::string error;
  if (!load_can_case(o.scenario, o.fw_config, o.node_config, o.overrides, setup, error)) {
    std::fprintf(stderr, "auv-sim can: %s\n", error.c_str());
    return 2;
  }
  const firmware::FirmwareConfig& fw = setup.fw;
  const can_node::NodeConfig& node = setup.node;
  const bool two_process = o.interface != "virtual";
  if (o.out_dir.empty()) {
    o.out_dir = "results/" + std::filesystem::path(o.scenario).stem().string() + "_" +
                (two_process ? o.interface : std::string("can"));
  }
  if (const int rc = refuse_contradicting_options(o, two_process); rc != 0) {
    return rc;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "auv-sim can: cannot create %s: %s\n", o.out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  const std::string csv = o.out_dir + "/can_steps.csv";
  const can_node::CanRunOptions ro = run_options(o, two_process, csv);
  CanCaseSetup run_setup;
  const CanEvaluation ev = run_case(setup, ro, two_process, run_setup);
  const can_node::CanRunResult& r = ev.run;
  if (!r.ok) {
    std::fprintf(stderr, "auv-sim can: %s\n", r.error.c_str());
    return 1;
  }
  if (!two_process && !can_node::write_steps_csv(csv, r.steps, error)) {
    std::fprintf(stderr, "auv-sim can: %s\n", error.c_str());
    return 1;
  }
  // The scenario as the run used it (its overrides applied).
  const sim::ScenarioConfig* scenario = &run_setup.scenario;
  const double transient_s = setup.scenario.sim.transient_s;
  const std::string rms = print_run_scores(o, ev, *scenario, node, transient_s);

  print_direct_comparison(ev, fw, rms);

  print_estimation(r.estimation, o.interface == "virtual");
  std::printf("%s", r.firmware_report.c_str());

  const FeasibilityReport feasibility = sim::analyse_feasibility(
      *scenario, sim::thruster_set(fw.allocation, fw.thruster_names, o.fw_config),
      node.start_trajectory_at_s);
  std::printf("%s", sim::feasibility_summary_lines(feasibility).c_str());

  print_time_sync(r, o.realtime);
  std::printf("free_running_samples: %llu\n",
              static_cast<unsigned long long>(r.free_running_samples));
  std::printf("%s", r.firmware_lines.c_str());
  std::printf("log: %s\n", ro.log_path.c_str());
  std::printf("csv: %s\n", csv.c_str());
  if (const std::string w = sim::feasibility_warning(feasibility); !w.empty())
    std::printf("%s\n", w.c_str());
  std::printf("%s%s", sensor_age_warnings(node, fw).c_str(), r.firmware_warnings.c_str());
  if (ev.scores_differ) {
    std::printf(
        "WARNING: the firmware started the trajectory at %s s, not at the scripted %s s: "
        "scored against the reference it tracked the position RMS is %.4f m (ratio %s to the "
        "direct loop); against a reference started at the scripted instant it would be %.4f m\n",
        fixed(r.firmware_start_s, 3).c_str(), fixed(r.scripted_start_s, 3).c_str(),
        r.position_rms_m, fixed(ev.ratio, 2).c_str(), r.position_rms_scripted_m);
  }
  return tracking_verdict(ev, node, scenario->sim.duration_s);
}

}  // namespace

void add_can_command(CLI::App& app, int* exit_code) {
  auto opts = std::make_shared<CanOptions>();
  CLI::App* cmd = app.add_subcommand(
      "can",
      "run the plant as a CAN node: with auv-fw in this process over the virtual bus "
      "(default), or against auv-fw on a SocketCAN interface");
  cmd->add_option("scenario", opts->scenario, "scenario file (sim_host/scenarios/*.toml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", opts->overrides,
                  "override a key: scenario dotted.key=value, node.<table>.<key>=value (the "
                  "node config) or fw.<table>.<key>=value (the auv-fw config)");
  cmd->add_option("--fw-config", opts->fw_config,
                  "auv-fw config: firmware (one process) and thruster geometry")
      ->capture_default_str();
  cmd->add_option("--node-config", opts->node_config, "sensor, thruster and topside model")
      ->capture_default_str();
  cmd->add_option("--can", opts->interface, "\"virtual\" (one process) or a SocketCAN interface")
      ->capture_default_str();
  cmd->add_flag("--realtime", opts->realtime,
                "SocketCAN only: run on the simulator's own real-time clock (no Sync)");
  cmd->add_flag("--bench", opts->bench,
                "SocketCAN only: a bench plant, run until Ctrl-C or SIGTERM (the scenario's "
                "duration is not an end), then write the summary and can_steps.csv");
  cmd->add_option("--clock-offset-s", opts->clock_offset_s,
                  "with --realtime: offset the simulator's own clock from CLOCK_MONOTONIC by this "
                  "many seconds (a clock error that TimeSync following must absorb), at most "
                  "one day either way")
      ->check(CLI::Range(-86400.0, 86400.0));
  cmd->add_option("--out", opts->out_dir,
                  "output folder (traffic.log, can_steps.csv); default results/<scenario>_can "
                  "in one process, results/<scenario>_<interface> over SocketCAN");
  cmd->add_option("--log", opts->log_path, "candump log path (default: OUT/traffic.log)");
  cmd->callback([opts, exit_code]() { *exit_code = run_can(*opts); });
}

}  // namespace auv::sitl
