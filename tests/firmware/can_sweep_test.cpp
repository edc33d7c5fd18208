// `auv-sim can`'s overrides of the node and auv-fw configs (--set node.* / fw.*), its honest
// scores (measured from the firmware's own trajectory start), and `auv-sim sweep` with
// runner = "can" (sitl's CanCaseRunner injected into sim_host's sweep): deterministic rows,
// the same with one thread or two, resumable.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "auv/control/kinematics.hpp"
#include "auv/control/reference.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/sweep.hpp"
#include "auv/sitl/can_case.hpp"

namespace {

namespace fs = std::filesystem;
namespace can_node = auv::sim::can_node;
using auv::sitl::CanCaseSetup;

const std::string kScenario = std::string(AUV_SIM_SCENARIO_DIR) + "/spiral_disturbed_ts50.toml";
const std::string kFw = AUV_FW_DEFAULT_CONFIG;
const std::string kNode = AUV_SIM_CAN_DEFAULT_NODE_CONFIG;

std::string load_error(const std::vector<std::string>& overrides) {
  CanCaseSetup s;
  std::string err;
  EXPECT_FALSE(auv::sitl::load_can_case(kScenario, kFw, kNode, overrides, s, err));
  return err;
}

fs::path temp_dir(const std::string& tag) {
  std::string templ = (fs::temp_directory_path() / ("auv_can_sweep_" + tag + "_XXXXXX")).string();
  EXPECT_NE(::mkdtemp(templ.data()), nullptr);
  return fs::path(templ);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// --set assignments go to the file their prefix names, the prefix removed.
TEST(CanOverrides, SplitByPrefixIntoScenarioNodeAndFirmware) {
  const auv::sitl::SplitOverrides s = auv::sitl::split_overrides(
      {"sim.duration_s=8", "node.dvl.rate_hz=1", "fw.controller.kind=tdc", "nodes.x=1"});
  EXPECT_EQ(s.scenario, (std::vector<std::string>{"sim.duration_s=8", "nodes.x=1"}));
  EXPECT_EQ(s.node, std::vector<std::string>{"dvl.rate_hz=1"});
  EXPECT_EQ(s.fw, std::vector<std::string>{"controller.kind=tdc"});
}

// node.* and fw.* values reach the structs through the files' own readers; everything else
// stays as the shipped files say.
TEST(CanOverrides, NodeAndFirmwareKeysReachTheirConfigs) {
  CanCaseSetup base;
  CanCaseSetup s;
  std::string err;
  ASSERT_TRUE(auv::sitl::load_can_case(kScenario, kFw, kNode, {}, base, err)) << err;
  ASSERT_TRUE(auv::sitl::load_can_case(
      kScenario, kFw, kNode,
      {"sim.duration_s=8.0", "node.dvl.rate_hz=1", "node.thrusters.time_constant_s=0.1",
       "node.noise.seed=7", "fw.controller.kind=nominal_gsta"},
      s, err))
      << err;
  EXPECT_EQ(s.scenario.sim.duration_s, 8.0);
  EXPECT_EQ(s.node.dvl.rate_hz, 1.0);
  EXPECT_EQ(s.node.thruster_time_constant_s, 0.1);
  EXPECT_EQ(s.node.noise_seed, 7U);
  EXPECT_EQ(s.fw.controller.kind, auv::control::ControllerKind::kNominalGsta);
  EXPECT_EQ(s.node.dvl.latency_ms, base.node.dvl.latency_ms);
  EXPECT_EQ(s.node.position.rate_hz, base.node.position.rate_hz);
  EXPECT_EQ(s.fw.loop.period_ms, base.fw.loop.period_ms);
}

// An unknown key, an unknown section, a value out of range or of the wrong kind: refused by the
// schema reader with the key named (never silently ignored).
TEST(CanOverrides, UnknownKeysAndBadValuesAreRefusedNamingTheKey) {
  std::string e = load_error({"node.dvl.bogus_hz=1"});
  EXPECT_NE(e.find("dvl.bogus_hz"), std::string::npos) << e;
  EXPECT_NE(e.find("node config"), std::string::npos) << e;
  e = load_error({"node.nosuch.x=1"});
  EXPECT_NE(e.find("[nosuch]"), std::string::npos) << e;
  e = load_error({"node.dvl.rate_hz=-1"});
  EXPECT_NE(e.find("dvl.rate_hz"), std::string::npos) << e;
  e = load_error({"fw.controller.bogus=1"});
  EXPECT_NE(e.find("controller.bogus"), std::string::npos) << e;
  e = load_error({"fw.controller.kind=warp_drive"});
  EXPECT_NE(e.find("controller.kind"), std::string::npos) << e;
  e = load_error({"fw.thrusters.x=1"});  // [[thrusters]] is an array of tables
  EXPECT_NE(e.find("'thrusters' is not a table"), std::string::npos) << e;
  e = load_error({"node.dvl"});
  EXPECT_NE(e.find("expected key=value"), std::string::npos) << e;
}

/// Rows of a run that the firmware started at `fw_start_s`, scripted at 1.0 s, the vehicle at
/// the origin throughout.
std::vector<can_node::CanRunStep> synthetic_steps(const auv::sim::ScenarioConfig& sc,
                                                  double fw_start_s) {
  std::vector<can_node::CanRunStep> steps;
  for (int k = 0; k <= 400; ++k) {
    can_node::CanRunStep s;
    s.t_s = 0.05 * k;
    s.tracking = s.t_s >= 1.0;  // as make_step_row() sets them: the scripted start
    if (s.tracking) {
      s.reference = auv::control::sample_trajectory(sc.trajectory, s.t_s - 1.0).pos;
      s.error = s.reference - s.truth;
      s.error(3) = auv::control::wrap_pi(s.error(3));
    }
    s.firmware_mode =
        static_cast<std::uint8_t>(s.t_s >= fw_start_s - 1e-9 ? auv::proto::VehicleMode::kTracking
                                                             : auv::proto::VehicleMode::kArmedHold);
    steps.push_back(s);
  }
  return steps;
}

// The firmware's start is its first tracking step on the wire; the rows are re-timed to it (the
// reference it tracked), and a start later than one period after the scripted instant warns.
TEST(HonestScore, RowsAreRetimedToTheFirmwareStartAndADelayWarns) {
  CanCaseSetup s;
  std::string err;
  ASSERT_TRUE(auv::sitl::load_can_case(kScenario, kFw, kNode, {"sim.duration_s=20.0"}, s, err));
  can_node::CanRunResult late;
  late.steps = synthetic_steps(s.scenario, 2.5);
  can_node::compute_run_metrics(s.scenario, s.node, late);
  EXPECT_NEAR(late.firmware_start_s, 2.5, 1e-9);
  EXPECT_EQ(late.scripted_start_s, 1.0);
  for (const can_node::CanRunStep& r : late.steps) {
    ASSERT_EQ(r.tracking, r.t_s >= 2.5 - 1e-9) << r.t_s;
    if (!r.tracking)
      continue;
    const auv::control::Vec4 ref =
        auv::control::sample_trajectory(s.scenario.trajectory, r.t_s - 2.5).pos;
    ASSERT_NEAR((r.reference - ref).norm(), 0.0, 1e-12) << r.t_s;
  }
  EXPECT_TRUE(can_node::scores_differ(late, 0.05));
  EXPECT_NE(late.position_rms_m, late.position_rms_scripted_m);

  can_node::CanRunResult on_time;
  on_time.steps = synthetic_steps(s.scenario, 1.0);
  can_node::compute_run_metrics(s.scenario, s.node, on_time);
  EXPECT_NEAR(on_time.firmware_start_s, 1.0, 1e-9);
  EXPECT_EQ(on_time.position_rms_m, on_time.position_rms_scripted_m);
  EXPECT_FALSE(can_node::scores_differ(on_time, 0.05));

  // Never tracked: nothing measured (NaN), and no warning (the caller reports the failure).
  can_node::CanRunResult never;
  never.steps = synthetic_steps(s.scenario, 1e9);
  can_node::compute_run_metrics(s.scenario, s.node, never);
  EXPECT_TRUE(std::isnan(never.firmware_start_s));
  EXPECT_TRUE(std::isnan(never.position_rms_m));
  EXPECT_FALSE(can_node::scores_differ(never, 0.05));
}

// The case: a DVL at 1 Hz delays arming (two agreeing samples before it is trusted), so
// the firmware starts the trajectory later than the scripted instant. Scored the old way (a
// reference started at the scripted instant) the run looks lost; against the reference the
// firmware tracked, which the rows now hold (equal to the firmware's own reference at every
// tracking step), it tracks. The direct loop is run over the same trajectory-time window.
TEST(HonestScore, DelayedArmRunIsScoredFromTheFirmwareStart) {
  CanCaseSetup s;
  std::string err;
  ASSERT_TRUE(auv::sitl::load_can_case(kScenario, kFw, kNode,
                                       {"sim.duration_s=20.0", "node.dvl.rate_hz=1"}, s, err))
      << err;
  const auv::sitl::CanEvaluation e = auv::sitl::run_can_case(s, can_node::CanRunOptions{});
  ASSERT_TRUE(e.run.ok) << e.run.error;
  ASSERT_TRUE(std::isfinite(e.run.firmware_start_s));
  EXPECT_GT(e.run.firmware_start_s, s.node.start_trajectory_at_s + 0.05);
  EXPECT_TRUE(e.scores_differ);
  EXPECT_LT(e.run.position_rms_m, 0.1);
  EXPECT_GT(e.run.position_rms_scripted_m, 3.0 * e.run.position_rms_m);
  std::size_t checked = 0;
  for (const can_node::CanRunStep& r : e.run.steps) {
    if (!r.has_firmware_reference)
      continue;
    ASSERT_TRUE(r.tracking) << r.t_s;
    ASSERT_NEAR((r.reference - r.firmware_reference).norm(), 0.0, 1e-9) << r.t_s;
    ++checked;
  }
  EXPECT_EQ(checked, e.tracking_steps);
  EXPECT_GT(checked, 100U);
  // The direct loop's window: the CAN run's trajectory time, [transient, duration - start].
  const auv::sim::ScenarioConfig w =
      auv::sim::direct_loop_window(s.scenario, e.run.firmware_start_s);
  EXPECT_NEAR(w.sim.duration_s, 20.0 - e.run.firmware_start_s, 1e-12);
  EXPECT_NEAR(w.disturbance.start_s, s.scenario.disturbance.start_s - e.run.firmware_start_s,
              1e-12);
  ASSERT_TRUE(e.direct.ok) << e.direct.error;
  EXPECT_EQ(e.ratio, e.run.position_rms_m / e.direct.metrics.position_rms_after_transient_m);
}

/// A CAN sweep spec of 2 short cases x 2 laws.
std::string tiny_can_spec(const fs::path& dir) {
  const fs::path p = dir / "tiny_can.toml";
  std::ofstream out(p);
  out << "scenario = \"" << kScenario << "\"\nrunner = \"can\"\nfw_config = \"" << kFw
      << "\"\nnode_config = \"" << kNode << "\"\ncontrollers = [\"gsta_tde\", \"nominal_gsta\"]\n"
      << "[set]\n\"sim.duration_s\" = 8.0\n"
      << "[grid]\n\"node.noise.seed\" = [1, 2]\n\"node.thrusters.time_constant_s\" = [0.1]\n";
  return p.string();
}

// Each case is deterministic: the same input gives the same row, one thread or two give the same
// results.csv bytes, and a case run alone (--case) is resumed into the same table.
TEST(CanSweep, TinySpecIsDeterministicAcrossJobsAndResumes) {
  const fs::path dir = temp_dir("tiny");
  auv::sim::SweepSpec spec;
  std::string err;
  ASSERT_TRUE(auv::sim::load_sweep_spec(tiny_can_spec(dir), spec, err)) << err;
  const std::unique_ptr<auv::sim::CanCaseRunner> runner = auv::sitl::make_can_case_runner();
  ASSERT_EQ(auv::sim::validate_sweep_cases(spec, std::nullopt, runner.get()), "");

  auv::sim::SweepOptions opt;
  opt.progress = false;
  opt.can = runner.get();
  auv::sim::SweepSummary sum;
  opt.out_dir = (dir / "one").string();
  opt.jobs = 1;
  ASSERT_EQ(auv::sim::run_sweep(spec, opt, sum), "");
  EXPECT_EQ(sum.ran, 2U);
  opt.out_dir = (dir / "two").string();
  opt.jobs = 2;
  ASSERT_EQ(auv::sim::run_sweep(spec, opt, sum), "");
  const std::string one = slurp(dir / "one" / "results.csv");
  EXPECT_EQ(one, slurp(dir / "two" / "results.csv"));
  std::istringstream lines(one);
  std::string line;
  std::vector<std::string> rows;
  while (std::getline(lines, line))
    rows.push_back(line);
  ASSERT_EQ(rows.size(), 5U) << one;  // header + 2 cases x 2 laws
  EXPECT_EQ(rows[0], auv::sim::sweep_csv_header(spec));
  EXPECT_EQ(rows[1].rfind("0,1,0.1,gsta_tde,", 0), 0U) << rows[1];
  EXPECT_EQ(rows[4].rfind("1,2,0.1,nominal_gsta,", 0), 0U) << rows[4];
  // Past case, seed, tau and law: the metrics; another noise seed gives other metrics.
  const auto metrics_of = [](const std::string& row) {
    std::size_t pos = 0;
    for (int i = 0; i < 4; ++i)
      pos = row.find(',', pos) + 1;
    return row.substr(pos);
  };
  EXPECT_NE(metrics_of(rows[1]), metrics_of(rows[3]));

  // The same case twice through the runner: the same metrics.
  auv::sim::CanCaseMetrics a;
  auv::sim::CanCaseMetrics b;
  const auv::sim::CanCaseInput in = auv::sim::can_case_input(
      spec, auv::sim::sweep_case(spec, 1), auv::control::ControllerKind::kGstaTde);
  ASSERT_EQ(runner->run(in, a), "");
  ASSERT_EQ(runner->run(in, b), "");
  EXPECT_EQ(a.position_rms_m, b.position_rms_m);
  EXPECT_EQ(a.estimate_position_rms_m, b.estimate_position_rms_m);
  EXPECT_EQ(a.tracking_steps, b.tracking_steps);
  EXPECT_GT(a.tracking_steps, 0U);
  EXPECT_TRUE(std::isfinite(a.ratio));

  // --case 1 alone, then the whole sweep: case 1 is resumed, the table is the same bytes.
  opt.out_dir = (dir / "resumed").string();
  opt.only_case = 1;
  ASSERT_EQ(auv::sim::run_sweep(spec, opt, sum), "");
  opt.only_case.reset();
  ASSERT_EQ(auv::sim::run_sweep(spec, opt, sum), "");
  EXPECT_EQ(sum.skipped, 1U);
  EXPECT_EQ(sum.ran, 1U);
  EXPECT_EQ(slurp(dir / "resumed" / "results.csv"), one);
  fs::remove_all(dir);
}

// A case the node config refuses stops validation with the case and the key named.
TEST(CanSweep, ValidationNamesTheCaseAndTheKey) {
  const fs::path dir = temp_dir("bad");
  const fs::path p = dir / "bad.toml";
  {
    std::ofstream out(p);
    out << "scenario = \"" << kScenario << "\"\nrunner = \"can\"\nfw_config = \"" << kFw
        << "\"\nnode_config = \"" << kNode << "\"\ncontrollers = [\"gsta_tde\"]\n"
        << "[grid]\n\"node.dvl.rate_hz\" = [3.0, 0.0]\n";
  }
  auv::sim::SweepSpec spec;
  std::string err;
  ASSERT_TRUE(auv::sim::load_sweep_spec(p.string(), spec, err)) << err;
  const std::unique_ptr<auv::sim::CanCaseRunner> runner = auv::sitl::make_can_case_runner();
  const std::string e = auv::sim::validate_sweep_cases(spec, std::nullopt, runner.get());
  EXPECT_NE(e.find("case 1 (node.dvl.rate_hz=0.0)"), std::string::npos) << e;
  EXPECT_NE(e.find("dvl.rate_hz"), std::string::npos) << e;
  // A scenario period the firmware's loop does not run at is refused before anything runs.
  auv::sim::CanCaseInput in = auv::sim::can_case_input(spec, auv::sim::sweep_case(spec, 0),
                                                       auv::control::ControllerKind::kGstaTde);
  in.overrides.insert(in.overrides.begin(), "sim.sample_period_s=0.1");
  EXPECT_NE(runner->validate(in).find("fw.loop.period_ms"), std::string::npos);
  in.overrides.insert(in.overrides.begin(), "fw.loop.period_ms=100.0");
  EXPECT_EQ(runner->validate(in), "");
  fs::remove_all(dir);
}

}  // namespace
