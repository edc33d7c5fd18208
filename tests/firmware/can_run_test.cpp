// The one-process `auv-sim can` run as a user sees it: the truth beside the firmware's estimate in
// can_steps.csv, the estimation metrics (recomputed here from the CSV), the NEES consistency
// figure, the direct-loop comparison and the reference feasibility in the summary.
#include "auv/sim/can_node/can_run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "auv/control/kinematics.hpp"
#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/firmware/drivers/lockstep.hpp"
#include "auv/hal/candump_log.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/measurement.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sim/vehicle_thrusters.hpp"
#include "auv/sitl/one_process_run.hpp"
#include "run_setup.hpp"

namespace {

namespace fs = std::filesystem;
using auv::sim::can_node::CanRunResult;
using auv::sim::can_node::CanRunStep;
using auv::sim::can_node::EstimationMetrics;

const std::string kScenarios = AUV_SIM_SCENARIO_DIR;

using auv::test::RunSetup;

RunSetup make_setup(double duration_s) {
  return auv::test::load_run_setup("spiral_disturbed_ts50.toml",
                                   {"sim.duration_s=" + std::to_string(duration_s)});
}

fs::path temp_dir(const std::string& tag) {
  std::string templ = (fs::temp_directory_path() / ("auv_can_run_" + tag + "_XXXXXX")).string();
  EXPECT_NE(::mkdtemp(templ.data()), nullptr);
  return fs::path(templ);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') {
    out.emplace_back();
  }
  return out;
}

// The CSV has the truth (pose and body velocity) and the firmware's estimate on every row, the
// standard deviations exactly where the estimator gave a covariance, and the estimation RMS of
// the summary is what the CSV's columns give (same window: trajectory time >= transient).
TEST(CanRun, StepsCsvHasTruthAndEstimateAndTheMetricsFollowFromIt) {
  const RunSetup s = make_setup(9.0);
  auv::sim::can_node::CanRunOptions opt;
  const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, opt);
  ASSERT_TRUE(r.ok) << r.error;
  const fs::path dir = temp_dir("csv");
  const std::string csv = (dir / "can_steps.csv").string();
  std::string err;
  ASSERT_TRUE(auv::sim::can_node::write_steps_csv(csv, r.steps, err)) << err;

  std::ifstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const std::vector<std::string> head = split(line);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < head.size(); ++i) {
    col[head[i]] = i;
  }
  const std::vector<std::string> truth = {"x_m",   "y_m",   "z_m",   "psi_rad",
                                          "u_m_s", "v_m_s", "w_m_s", "r_rad_s"};
  for (const std::string& c : truth) {
    ASSERT_TRUE(col.count(c)) << c;
    ASSERT_TRUE(col.count("est_" + c)) << c;
    ASSERT_TRUE(col.count("std_" + c)) << c;
  }
  ASSERT_EQ(head.size(), 42U);  // 22 columns before, then 4 truth velocities, 8 + 8

  std::array<double, 8> sum_sq{};
  std::size_t n = 0, rows = 0;
  const double window_start_s = s.node.start_trajectory_at_s + s.scenario.sim.transient_s;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split(line);
    ASSERT_EQ(f.size(), head.size()) << line;
    const CanRunStep& step = r.steps[rows];
    ++rows;
    for (std::size_t i = 0; i < 8; ++i) {
      EXPECT_FALSE(f[col["est_" + truth[i]]].empty()) << line;
      EXPECT_EQ(f[col["std_" + truth[i]]].empty(), !step.has_covariance) << line;
    }
    const double t = std::stod(f[col["t_s"]]);
    if (t < window_start_s - 1e-9) {
      continue;
    }
    for (std::size_t i = 0; i < 8; ++i) {
      double e = std::stod(f[col["est_" + truth[i]]]) - std::stod(f[col[truth[i]]]);
      if (i == 3) {
        e = auv::control::wrap_pi(e);
      }
      sum_sq[i] += e * e;
    }
    ++n;
  }
  ASSERT_EQ(rows, r.steps.size());
  const EstimationMetrics& m = r.estimation;
  ASSERT_EQ(m.samples, n);
  ASSERT_GT(n, 50U);
  for (std::size_t i = 0; i < 8; ++i) {
    const double from_csv = std::sqrt(sum_sq[i] / static_cast<double>(n));
    ASSERT_TRUE(std::isfinite(m.rms[i])) << truth[i];
    // The CSV keeps the truth pose at 1e-6; the rest at 9 significant digits.
    EXPECT_NEAR(m.rms[i], from_csv, 2e-6) << truth[i];
  }
  EXPECT_NEAR(m.position_rms_m * m.position_rms_m,
              m.rms[0] * m.rms[0] + m.rms[1] * m.rms[1] + m.rms[2] * m.rms[2], 1e-12);
  EXPECT_NEAR(m.velocity_rms_m_s * m.velocity_rms_m_s,
              m.rms[4] * m.rms[4] + m.rms[5] * m.rms[5] + m.rms[6] * m.rms[6], 1e-12);
  bool any_cov = false;
  for (const CanRunStep& st : r.steps) {
    any_cov = any_cov || st.has_covariance;
  }
  // NEES only where the estimator reports a covariance.
  EXPECT_EQ(std::isfinite(m.nees_in_bounds_share), any_cov);
  fs::remove_all(dir);
}

/// One step in the window with the given estimate error (in sigmas) and covariance diag(sigma^2).
CanRunStep step_with_error(double t_s, double sigmas, bool covariance) {
  CanRunStep s;
  s.t_s = t_s;
  s.tracking = true;
  s.truth << 1.0, 2.0, 3.0, 3.1;
  s.truth_body_vel << 0.5, -0.2, 0.1, 0.05;
  auv::firmware::NavVector sigma;
  sigma << 0.02, 0.02, 0.01, 0.01, 0.01, 0.01, 0.005, 0.002;
  s.has_estimate = true;
  s.estimate << s.truth, s.truth_body_vel;
  s.estimate += sigmas * sigma;
  // Heading estimate on the other side of +-pi: the error is the wrapped one.
  s.estimate(3) -= 2.0 * std::numbers::pi;
  s.has_covariance = covariance;
  s.covariance = sigma.cwiseAbs2().asDiagonal();
  return s;
}

// NEES: e = 1 sigma on every state gives 8 (inside [2.18, 17.53]) and 3 on each 3-dof block
// (inside [0.216, 9.35]); 0.1 sigma is below the lower bound, 3 sigma above the upper one; a
// covariance that is not positive definite never counts as inside; no covariance, no figure.
TEST(CanRun, NeesShareCountsStepsInsideTheTwoSidedBounds) {
  RunSetup s = make_setup(40.0);
  std::vector<CanRunStep> steps;
  const double t0 = s.node.start_trajectory_at_s + s.scenario.sim.transient_s;
  steps.push_back(step_with_error(t0, 1.0, true));
  steps.push_back(step_with_error(t0 + 0.05, 0.1, true));
  steps.push_back(step_with_error(t0 + 0.10, 3.0, true));
  CanRunStep bad = step_with_error(t0 + 0.15, 1.0, true);
  bad.covariance(0, 0) = -1.0;
  steps.push_back(bad);
  steps.push_back(step_with_error(t0 - 0.05, 1.0, true));  // before the window: not counted
  const EstimationMetrics m =
      auv::sim::can_node::compute_estimation_metrics(s.scenario, s.node, steps);
  EXPECT_EQ(m.samples, 4U);
  EXPECT_EQ(m.nees_samples, 4U);
  EXPECT_DOUBLE_EQ(m.nees_in_bounds_share, 0.25);
  EXPECT_DOUBLE_EQ(m.position_nees_in_bounds_share, 0.25);
  // The broken variance is x's: the velocity block of that step is fine and inside.
  EXPECT_DOUBLE_EQ(m.velocity_nees_in_bounds_share, 0.5);
  EXPECT_TRUE(std::isinf(m.nees_mean));
  // Yaw error wrapped: sigma_psi = 0.01 rad times (1, 0.1, 3, 1).
  EXPECT_NEAR(m.rms[3], 0.01 * std::sqrt((1.0 + 0.01 + 9.0 + 1.0) / 4.0), 1e-12);

  steps.pop_back();
  steps.pop_back();
  const EstimationMetrics m3 =
      auv::sim::can_node::compute_estimation_metrics(s.scenario, s.node, steps);
  EXPECT_NEAR(m3.nees_mean, (8.0 + 0.08 + 72.0) / 3.0, 1e-9);

  for (CanRunStep& st : steps) {
    st.has_covariance = false;
  }
  const EstimationMetrics none =
      auv::sim::can_node::compute_estimation_metrics(s.scenario, s.node, steps);
  EXPECT_EQ(none.samples, 3U);
  EXPECT_EQ(none.nees_samples, 0U);
  EXPECT_TRUE(std::isnan(none.nees_in_bounds_share));
  EXPECT_TRUE(std::isnan(none.nees_mean));
  EXPECT_TRUE(std::isfinite(none.position_rms_m));
}

// The direct loop beside the CAN run uses the firmware config's controller: with the shipped
// files (gains equal to the scenario's) it is exactly `auv-sim run --controllers <kind>`, and a
// different kind in the firmware config changes it accordingly.
TEST(CanRun, DirectLoopUsesTheFirmwareControllerSettings) {
  RunSetup s = make_setup(20.0);
  for (const auv::control::ControllerKind kind :
       {auv::control::ControllerKind::kGstaTde, auv::control::ControllerKind::kPid}) {
    s.fw.controller.kind = kind;
    const auv::sim::DirectLoopResult d = auv::sim::run_direct_loop(s.scenario, s.fw.controller);
    ASSERT_TRUE(d.ok) << d.error;
    auv::sim::ScenarioConfig sc = s.scenario;
    sc.sim.controllers = {kind};
    auv::sim::IdealMeasurement ideal;
    const auv::sim::ScenarioRun run = auv::sim::run_scenario(sc, ideal);
    EXPECT_EQ(d.metrics.position_rms_after_transient_m,
              auv::sim::compute_metrics(sc, run).front().position_rms_after_transient_m);
    EXPECT_EQ(d.metrics.kind, kind);
  }
  s.fw.controller.kind = auv::control::ControllerKind::kGstaTde;
  const double base =
      auv::sim::run_direct_loop(s.scenario, s.fw.controller).metrics.position_rms_after_transient_m;
  s.fw.controller.delta.setZero();  // the firmware's Delta, not the scenario's, is used
  EXPECT_NE(
      auv::sim::run_direct_loop(s.scenario, s.fw.controller).metrics.position_rms_after_transient_m,
      base);
}

// The realistic mission flies over CAN with realistic thrusters: the survey spiral with the
// 100 N config and the default (4 Hz DVL) sensors tracks within 15 cm RMS (measured 5.5 cm with
// the hold estimator) and exact tracking of it needs less than half of any thruster.
TEST(CanRun, SurveyMissionFliesWithRealisticThrusters) {
  RunSetup s = make_setup(60.0);
  const auv::sim::ScenarioLoad l =
      auv::sim::load_scenario_file(kScenarios + "/survey_spiral_realistic_ts50.toml", {});
  ASSERT_TRUE(l.config.has_value()) << l.error;
  std::string err;
  ASSERT_TRUE(auv::firmware::load_config(std::string(AUV_FW_CONFIG_DIR) + "/auv-fw-realistic.toml",
                                         s.fw, err))
      << err;
  const CanRunResult r = auv::sitl::run_one_process(*l.config, s.node, s.fw, {});
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.missed_steps, 0U);
  EXPECT_LT(r.position_rms_m, 0.15);
  EXPECT_EQ(r.steps.back().firmware_mode, 3U);  // still tracking at the end
  const auv::sim::FeasibilityReport f = auv::sim::analyse_feasibility(
      *l.config, auv::sim::thruster_set(s.fw.allocation, s.fw.thruster_names, "realistic"),
      s.node.start_trajectory_at_s);
  ASSERT_TRUE(f.valid);
  EXPECT_LT(f.peak_share, 0.5);
}

struct CliResult {
  int exit_code = -1;
  std::string out;
};

CliResult run_cli(const std::string& args) {
  const fs::path dir = temp_dir("cli");
  const std::string log = (dir / "out.txt").string();
  const std::string cmd = std::string("'") + AUV_SIM_EXE + "' " + args + " > '" + log + "' 2>&1";
  // NOLINTNEXTLINE(bugprone-command-processor): the test runs the tool as a user's shell would
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(log);
  std::ostringstream s;
  s << in.rdbuf();
  r.out = s.str();
  fs::remove_all(dir);
  return r;
}

std::string value_of(const std::string& out, const std::string& key) {
  const std::string k = "\n" + key + ": ";
  const std::size_t p = out.find(k);
  if (p == std::string::npos) {
    return {};
  }
  const std::size_t b = p + k.size();
  return out.substr(b, out.find('\n', b) - b);
}

// `auv-sim can` prints its own RMS, the direct loop's and their ratio with one sentence, the
// estimation figures and the reference feasibility; thrusters too small for the reference give a
// WARNING line.
TEST(CanRun, SummaryShowsDirectLoopEstimateAndFeasibility) {
  const fs::path out = temp_dir("summary");
  const std::string scen = kScenarios + "/spiral_disturbed_ts50.toml";
  const CliResult r =
      run_cli("can '" + scen + "' --set sim.duration_s=12 --out '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const double can_rms = std::stod(value_of(r.out, "position_rms_m"));
  const double direct = std::stod(value_of(r.out, "direct_loop_position_rms_m"));
  const double ratio = std::stod(value_of(r.out, "can_over_direct_ratio"));
  EXPECT_GT(direct, 0.0);
  EXPECT_NEAR(ratio, can_rms / direct, 0.01 * ratio + 0.01);
  EXPECT_EQ(value_of(r.out, "direct_loop_controller"), "gsta_tde");
  EXPECT_NE(r.out.find("\nThrough the firmware over CAN gsta_tde tracks to "), std::string::npos)
      << r.out;
  EXPECT_TRUE(std::isfinite(std::stod(value_of(r.out, "estimate_position_rms_m")))) << r.out;
  EXPECT_FALSE(value_of(r.out, "estimate_nees_in_95_share").empty());
  EXPECT_EQ(value_of(r.out, "reference_feasible"), "yes") << r.out;
  EXPECT_EQ(r.out.find("WARNING"), std::string::npos) << r.out;
  const std::string head = [&] {
    std::ifstream in(out / "can_steps.csv");
    std::string l;
    std::getline(in, l);
    return l;
  }();
  EXPECT_NE(head.find(",est_x_m,"), std::string::npos) << head;

  const CliResult small =
      run_cli("can '" + scen + "' --set sim.duration_s=7 --fw-config '" + AUV_FW_CONFIG_DIR +
              "/auv-fw-realistic.toml' --out '" + out.string() + "'");
  EXPECT_EQ(value_of(small.out, "reference_feasible"), "no") << small.out;
  EXPECT_NE(small.out.find("\nWARNING: exact tracking of this reference needs "), std::string::npos)
      << small.out;
  fs::remove_all(out);
}

// Without ESC telemetry the firmware finds a slow thruster's lag from the vehicle's acceleration
// on the disturbed spiral (a closed loop in a turn: the axis coupling, drag and the last period's
// extrapolation all bias that fit) and tracks as it does with telemetry. Before the fit took them
// out, this 200 ms plant came out at 171 / 102 ms and the run was 13.6 times the direct loop.
TEST(CanRun, SlowThrusterLagIsFoundWithoutTelemetry) {
  const fs::path out = temp_dir("lag");
  const CliResult r =
      run_cli("can '" + kScenarios + "/spiral_disturbed_ts50.toml' " +
              "--set node.thrusters.time_constant_s=0.2 " +
              "--set fw.allocation.use_telemetry=false --out '" + out.string() + "'");
  fs::remove_all(out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* group : {"thruster_lag_heave", "thruster_lag_horizontal"}) {
    std::istringstream line(value_of(r.out, group));
    std::string key;
    std::string source;
    double tau_ms = 0.0;
    line >> key >> tau_ms >> key >> source;
    EXPECT_EQ(source, "acceleration") << group << ": " << r.out;
    EXPECT_NEAR(tau_ms, 200.0, 20.0) << group;
  }
  EXPECT_LT(std::stod(value_of(r.out, "can_over_direct_ratio")), 1.3) << r.out;
}

// A run in which the firmware never tracks (here it requires a topside heartbeat the simulator
// does not send, so every arm is refused) measured nothing: exit 1 with the reason, not 0.
TEST(CanRun, NeverTrackingRunIsAFailure) {
  const fs::path out = temp_dir("never_tracked");
  std::ifstream in(std::string(AUV_FW_CONFIG_DIR) + "/auv-fw.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string cfg = text.str();
  const std::string key = "require_topside = false";
  ASSERT_NE(cfg.find(key), std::string::npos);
  cfg.replace(cfg.find(key), key.size(), "require_topside = true");
  const fs::path fw = out / "fw.toml";
  std::ofstream(fw) << cfg;
  const std::string scen = kScenarios + "/spiral_disturbed_ts50.toml";
  const CliResult r = run_cli("can '" + scen + "' --set sim.duration_s=8 --fw-config '" +
                              fw.string() + "' --out '" + out.string() + "'");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_EQ(value_of(r.out, "tracking_steps"), "0") << r.out;
  EXPECT_NE(r.out.find("the firmware never tracked the trajectory"), std::string::npos) << r.out;
}

// The bench plant is a two-process mode: with the virtual bus (lock-step, ends with its
// scenario) --bench is bad input, exit 2 with the reason, and nothing runs. A run that never
// tracked says why in its score instead of printing "nan".
TEST(CanRun, BenchNeedsASocketCanInterfaceAndNoScoreIsNan) {
  const std::string scen = kScenarios + "/spiral_disturbed_ts50.toml";
  const CliResult bench = run_cli("can '" + scen + "' --bench");
  EXPECT_EQ(bench.exit_code, 2) << bench.out;
  EXPECT_NE(bench.out.find("--bench needs a SocketCAN interface"), std::string::npos) << bench.out;
  const fs::path out = temp_dir("never_started");
  const CliResult idle =
      run_cli("can '" + scen + "' --set sim.duration_s=8 --set node.topside.arm_at_s=-1 " +
              "--set node.topside.start_trajectory_at_s=-1 --out '" + out.string() + "'");
  EXPECT_EQ(idle.exit_code, 0) << idle.out;
  EXPECT_EQ(value_of(idle.out, "position_rms_m"), "n/a (the firmware never tracked)") << idle.out;
  EXPECT_EQ(idle.out.find("nan m RMS"), std::string::npos) << idle.out;
  for (const char* key : {"\nposition_rms_m: nan", "_rms_disturbed_m: nan", "yaw_rms_rad: nan",
                          "estimate_position_rms_m: nan"})
    EXPECT_EQ(idle.out.find(key), std::string::npos) << key << "\n" << idle.out;
}

/// `path`'s text with the first `from` replaced by `to` (which must exist).
std::string file_with(const std::string& path, const std::string& from, const std::string& to) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from << " not in " << path;
  if (at != std::string::npos) {
    s.replace(at, from.size(), to);
  }
  return s;
}

// A node DVL 450 ms late with the firmware config left as shipped (it declares at most 300 ms):
// the summary names the mismatch, counts the DVL samples the filter dropped for age and says so
// in a WARNING naming the sensor, the count and the horizon. Declared in the firmware config, the
// "auto" horizon follows (550 ms) and nothing is dropped or warned about.
TEST(CanRun, SamplesDroppedForAgeAreWarnedAbout) {
  const fs::path out = temp_dir("fusion_age");
  const std::string node_text = file_with(kScenarios + "/../can_node/config/sensors_default.toml",
                                          "latency_ms = 60.0 ", "latency_ms = 450.0 ");
  const fs::path node = out / "node.toml";
  std::ofstream(node) << node_text;
  const std::string scen = kScenarios + "/spiral_disturbed_ts50.toml";
  const CliResult r = run_cli("can '" + scen + "' --set sim.duration_s=8 --node-config '" +
                              node.string() + "' --out '" + out.string() + "'");
  EXPECT_EQ(value_of(r.out, "nav_fusion_horizon"),
            "400 ms (auto: dvl worst age 350 ms + one 50 ms period)")
      << r.out;
  const std::string drops = value_of(r.out, "nav_dropped_too_old");
  ASSERT_EQ(drops.rfind("dvl ", 0), 0U) << r.out;
  const std::string dvl_count = drops.substr(4, drops.find(' ', 4) - 4);
  EXPECT_GT(std::stoi(dvl_count), 10) << drops;
  EXPECT_NE(drops.find(" position 0 depth 0 ahrs 0 ring_full 0"), std::string::npos) << drops;
  EXPECT_NE(r.out.find("\nWARNING: the node config's dvl samples are 500 ms old on arrival, the "
                       "firmware config declares at most 350 ms"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\nWARNING: navigation dropped " + dvl_count +
                       " dvl samples older than its 400 ms fusion horizon on arrival"),
            std::string::npos)
      << r.out;

  const fs::path fw = out / "fw.toml";
  std::ofstream(fw) << file_with(std::string(AUV_FW_CONFIG_DIR) + "/auv-fw.toml",
                                 "max_latency_ms = 300.0           # the worst DVL",
                                 "max_latency_ms = 450.0           # the worst DVL");
  const CliResult ok =
      run_cli("can '" + scen + "' --set sim.duration_s=8 --node-config '" + node.string() +
              "' --fw-config '" + fw.string() + "' --out '" + out.string() + "'");
  EXPECT_EQ(ok.exit_code, 0) << ok.out;
  EXPECT_EQ(value_of(ok.out, "nav_fusion_horizon"),
            "550 ms (auto: dvl worst age 500 ms + one 50 ms period)")
      << ok.out;
  EXPECT_EQ(value_of(ok.out, "nav_dropped_too_old"), "dvl 0 position 0 depth 0 ahrs 0 ring_full 0");
  // (The 550 ms horizon initialises the filter after the scripted arm: the start is late, and
  // that WARNING is right; none about the sensors' ages.)
  EXPECT_EQ(ok.out.find("WARNING: navigation dropped"), std::string::npos) << ok.out;
  EXPECT_EQ(ok.out.find("WARNING: the node config's"), std::string::npos) << ok.out;
  EXPECT_LT(std::stod(value_of(ok.out, "position_rms_m")), 0.05) << ok.out;
  fs::remove_all(out);
}

/// Records every frame the firmware sends, then passes it on.
class SendRecorder final : public auv::hal::CanBus {
 public:
  explicit SendRecorder(auv::hal::CanBus& inner) : inner_(inner) {}
  auv::hal::SendResult send(const auv::proto::CanFrame& f) override {
    sent.push_back(f);
    return inner_.send(f);
  }
  /// Receives the plant's side only: the recorded firmware's own frames would be a second
  /// firmware on the bus (the loop detects it and failsafes; docs/firmware.md, "Fault matrix"),
  /// so a replay leaves them out, as vcan_e2e.sh does before canplayer.
  bool receive(auv::hal::RxFrame& out) override {
    while (inner_.receive(out)) {
      const auv::proto::MessageSpec* spec = auv::proto::find_spec(out.frame.id);
      if (spec == nullptr || spec->sender != "Firmware") {
        return true;
      }
    }
    return false;
  }
  auv::hal::BusStats stats() const override { return inner_.stats(); }
  std::vector<auv::proto::CanFrame> sent;

 private:
  auv::hal::CanBus& inner_;
};

std::string setpoint_text(const auv::proto::CanFrame& f) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%03X#", static_cast<unsigned>(f.id));
  std::string out = buf;
  for (std::size_t i = 0; i < f.len; ++i) {
    std::snprintf(buf, sizeof buf, "%02X", f.data[i]);
    out += buf;
  }
  return out;
}

// Replaying a run's candump log into a fresh firmware (as `canplayer` does into auv-fw
// --lockstep, here on the host without CAN) gives the recorded setpoint frames byte for byte,
// arm handshake included (a fixed nonce seed, as bench replay needs), then the stop's three
// disarmed zero frames.
TEST(CanRun, ReplayOfTheLogGivesTheSameSetpoints) {
  RunSetup s = make_setup(10.0);
  s.fw.authority.nonce_seed = 20261215;
  const fs::path dir = temp_dir("replay");
  auv::sim::can_node::CanRunOptions opt;
  opt.log_path = (dir / "traffic.log").string();
  const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, opt);
  ASSERT_TRUE(r.ok) << r.error;

  auv::hal::CandumpReplayBus replay;
  std::string err;
  ASSERT_TRUE(replay.open(opt.log_path, err)) << err;
  std::vector<std::string> recorded;
  {
    auv::hal::CandumpReplayBus scan;
    ASSERT_TRUE(scan.open(opt.log_path, err)) << err;
    auv::hal::RxFrame rx;
    while (scan.receive(rx)) {
      if (rx.frame.id >= 0x100 && rx.frame.id <= 0x102)
        recorded.push_back(setpoint_text(rx.frame));
    }
  }
  SendRecorder bus(replay);
  auv::firmware::CanAdapter loop(s.fw, bus);
  auv::firmware::LockstepDriver driver(loop);
  for (;;) {
    const auv::firmware::LockstepResult attempt = driver.poll_and_step();
    if (!attempt.stepped && attempt.frames == 0) {
      break;
    }
  }
  loop.shutdown(auv::firmware::StopReason::kIdle);
  std::vector<std::string> replayed;
  for (const auv::proto::CanFrame& f : bus.sent) {
    if (f.id >= 0x100 && f.id <= 0x102)
      replayed.push_back(setpoint_text(f));
  }
  ASSERT_GT(recorded.size(), 3U * 150U);  // 10 s at 50 ms: three frames a step
  ASSERT_EQ(replayed.size(), recorded.size() + 3);
  std::size_t first_diff = recorded.size();
  for (std::size_t i = 0; i < recorded.size(); ++i) {
    if (recorded[i] != replayed[i]) {
      first_diff = i;
      break;
    }
  }
  EXPECT_EQ(first_diff, recorded.size())
      << "first differing setpoint frame " << first_diff << ": recorded "
      << (first_diff < recorded.size() ? recorded[first_diff] : "") << " replayed "
      << (first_diff < recorded.size() ? replayed[first_diff] : "");
  EXPECT_EQ(loop.modes().counters().failsafe_entries, 0U);
  EXPECT_EQ(loop.counters().own_id_frames, 0U);
  EXPECT_EQ(loop.counters().time_faults, 0U);
  EXPECT_EQ(loop.counters().sync_irregular, 0U);
}

}  // namespace
