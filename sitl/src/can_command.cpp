#include "auv/sitl/can_command.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "auv/firmware/config.hpp"
#include "auv/hal/protocol_messages.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/feasibility.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sim/vehicle_thrusters.hpp"
#include "auv/sitl/one_process_run.hpp"

namespace auv::sitl {
namespace {

namespace can_node = sim::can_node;
using sim::DirectLoopResult;
using sim::FeasibilityReport;
using sim::ScenarioLoad;

struct CanOptions {
  std::string scenario;
  std::vector<std::string> overrides;
  std::string fw_config = AUV_FW_DEFAULT_CONFIG;
  std::string node_config = AUV_SIM_CAN_DEFAULT_NODE_CONFIG;
  std::string interface = "virtual";
  bool realtime = false;
  double clock_offset_s = 0.0;
  std::string out_dir;  ///< empty: results/<scenario-name>_can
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

void print_estimation(const can_node::EstimationMetrics& m, bool one_process) {
  static constexpr const char* kNames[8] = {"x_m",   "y_m",   "z_m",   "psi_rad",
                                            "u_m_s", "v_m_s", "w_m_s", "r_rad_s"};
  if (!one_process) {
    std::printf(
        "estimate: not on the wire in a two-process run (can_steps.csv has the truth only)\n");
  }
  std::printf("estimate_samples: %zu\n", m.samples);
  for (std::size_t i = 0; i < 8; ++i)
    std::printf("estimate_rms_%s: %s\n", kNames[i], f4(m.rms[i]).c_str());
  std::printf("estimate_position_rms_m: %s\n", f4(m.position_rms_m).c_str());
  std::printf("estimate_velocity_rms_m_s: %s\n", f4(m.velocity_rms_m_s).c_str());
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

int run_can(CanOptions o) {
  const ScenarioLoad sl = sim::load_scenario_file(o.scenario, o.overrides);
  if (!sl.config) {
    std::fprintf(stderr, "auv-sim can: %s\n", sl.error.c_str());
    return 2;
  }
  if (o.out_dir.empty()) {
    o.out_dir = "results/" + std::filesystem::path(o.scenario).stem().string() + "_can";
  }
  firmware::FirmwareConfig fw;
  std::string error;
  if (!firmware::load_config(o.fw_config, fw, error)) {
    std::fprintf(stderr, "auv-sim can: %s: %s\n", o.fw_config.c_str(), error.c_str());
    return 2;
  }
  can_node::NodeConfig node;
  if (!can_node::load_node_config(o.node_config, node, error)) {
    std::fprintf(stderr, "auv-sim can: %s: %s\n", o.node_config.c_str(), error.c_str());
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
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "auv-sim can: cannot create %s: %s\n", o.out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  can_node::CanRunOptions ro;
  ro.interface = o.interface;
  ro.realtime = o.realtime;
  ro.clock_offset_s = o.clock_offset_s;
  ro.log_path = o.log_path.empty() ? o.out_dir + "/traffic.log" : o.log_path;
  const can_node::CanRunResult r =
      o.interface == "virtual" ? run_one_process(*sl.config, node, fw, ro)
                               : can_node::run_socketcan(*sl.config, node, fw.allocation, ro);
  if (!r.ok) {
    std::fprintf(stderr, "auv-sim can: %s\n", r.error.c_str());
    return 1;
  }
  const std::string csv = o.out_dir + "/can_steps.csv";
  if (!can_node::write_steps_csv(csv, r.steps, error)) {
    std::fprintf(stderr, "auv-sim can: %s\n", error.c_str());
    return 1;
  }
  std::printf("scenario: %s\n", sl.config->name.c_str());
  std::printf("mode: %s, %s\n",
              o.interface == "virtual" ? "one process (virtual bus)" : o.interface.c_str(),
              o.realtime ? "real time" : "lock-step");
  std::printf("steps: %zu\n", r.steps.size());
  std::printf("missed_steps: %llu\n", static_cast<unsigned long long>(r.missed_steps));
  std::printf("frames_sent: %llu\n", static_cast<unsigned long long>(r.frames_sent));
  std::printf("setpoint_frames: %llu\n", static_cast<unsigned long long>(r.setpoint_frames));
  std::printf("position_rms_m: %.4f\n", r.position_rms_m);
  std::printf("position_max_m: %.4f\n", r.position_max_m);
  std::printf("position_rms_disturbed_m: %.4f\n", r.position_rms_disturbed_m);
  std::printf("position_max_disturbed_m: %.4f\n", r.position_max_disturbed_m);
  std::printf("yaw_rms_rad: %.4f\n", r.yaw_rms_rad);

  // What the sensors and the CAN path cost: the same scenario and the firmware's controller
  // (kind, gains, Ts, h, Delta, model) in the direct lock-step loop, full true state every period.
  const DirectLoopResult direct = sim::run_direct_loop(*sl.config, fw.controller);
  const std::string law(control::to_string(fw.controller.kind));
  if (direct.ok) {
    const double d = direct.metrics.position_rms_after_transient_m;
    const double ratio = r.position_rms_m / d;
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
  } else {
    std::printf("direct_loop_position_rms_m: nan\n");
    std::printf("can_over_direct_ratio: nan\n");
    std::printf("direct loop not run: %s\n", direct.error.c_str());
  }

  print_estimation(r.estimation, o.interface == "virtual");
  std::printf("%s", r.firmware_lines.c_str());

  const FeasibilityReport feasibility = sim::analyse_feasibility(
      *sl.config, sim::thruster_set(fw.allocation, fw.thruster_names, o.fw_config),
      node.start_trajectory_at_s);
  std::printf("%s", sim::feasibility_summary_lines(feasibility).c_str());

  const can_node::TimeSyncReport& ts = r.time_sync;
  if (ts.following) {
    const hal::TimeSyncFollowerCounters& c = r.time_sync_counters;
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
    std::printf("time_sync: not followed (%s)\n", o.realtime
                                                      ? "node config time.follow_time_sync = false"
                                                      : "lock-step: Sync is the time reference");
  }
  std::printf("free_running_samples: %llu\n",
              static_cast<unsigned long long>(r.free_running_samples));
  std::printf("log: %s\n", ro.log_path.c_str());
  std::printf("csv: %s\n", csv.c_str());
  if (const std::string w = sim::feasibility_warning(feasibility); !w.empty())
    std::printf("%s\n", w.c_str());
  // A run whose scripted topside started the trajectory but whose firmware never tracked it
  // measured nothing: a failure, not a result (auv-fw's refusals say why).
  std::size_t tracking_steps = 0;
  for (const can_node::CanRunStep& st : r.steps) {
    tracking_steps +=
        st.firmware_mode == static_cast<std::uint8_t>(hal::proto::VehicleMode::kTracking) ? 1 : 0;
  }
  std::printf("tracking_steps: %zu\n", tracking_steps);
  const bool start_commanded = node.arm_at_s >= 0.0 && node.start_trajectory_at_s >= 0.0 &&
                               node.start_trajectory_at_s < sl.config->sim.duration_s;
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
  cmd->add_option("--set", opts->overrides, "override a scenario key: dotted.key=value");
  cmd->add_option("--fw-config", opts->fw_config,
                  "auv-fw config: firmware (one process) and thruster geometry")
      ->capture_default_str();
  cmd->add_option("--node-config", opts->node_config, "sensor, thruster and topside model")
      ->capture_default_str();
  cmd->add_option("--can", opts->interface, "\"virtual\" (one process) or a SocketCAN interface")
      ->capture_default_str();
  cmd->add_flag("--realtime", opts->realtime,
                "SocketCAN only: run on the simulator's own real-time clock (no Sync)");
  cmd->add_option("--clock-offset-s", opts->clock_offset_s,
                  "with --realtime: offset the simulator's own clock from CLOCK_MONOTONIC by this "
                  "many seconds (a clock error that TimeSync following must absorb), at most "
                  "one day either way")
      ->check(CLI::Range(-86400.0, 86400.0));
  cmd->add_option("--out", opts->out_dir,
                  "output folder (traffic.log, can_steps.csv); default results/<scenario>_can");
  cmd->add_option("--log", opts->log_path, "candump log path (default: OUT/traffic.log)");
  cmd->callback([opts, exit_code]() { *exit_code = run_can(*opts); });
}

}  // namespace auv::sitl
