// Sweep specs (auv/sim/sweep.hpp): parsing and its errors, grid and random expansion (the same
// cases for the same seed, whatever N), and the swept keys checked by the scenario loader.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "auv/sim/sweep.hpp"

namespace {

namespace fs = std::filesystem;
using auv::sim::SweepCase;
using auv::sim::SweepMode;
using auv::sim::SweepSpec;

const std::string kBase = std::string(AUV_SIM_SCENARIO_DIR) + "/spiral_disturbed_ts50.toml";

/// Writes `body` (after a scenario line naming the base scenario) to a fresh spec file.
std::string spec_file(const std::string& body, const bool with_scenario = true) {
  static int n = 0;
  const fs::path dir = fs::temp_directory_path() /
                       ("auv_sweep_spec_" + std::to_string(::getpid()) + "_" + std::to_string(n++));
  fs::create_directories(dir);
  const fs::path p = dir / "spec.toml";
  std::ofstream out(p);
  if (with_scenario) {
    out << "scenario = \"" << kBase << "\"\n";
  }
  out << body;
  return p.string();
}

std::string load_error(const std::string& body, const bool with_scenario = true) {
  SweepSpec spec;
  std::string err;
  EXPECT_FALSE(auv::sim::load_sweep_spec(spec_file(body, with_scenario), spec, err)) << body;
  return err;
}

TEST(SweepSpec, GridExpandsToTheCrossProductLastKeyFastest) {
  SweepSpec spec;
  std::string err;
  ASSERT_TRUE(auv::sim::load_sweep_spec(
      spec_file("controllers = [\"gsta_tde\", \"tdc\"]\n[set]\n\"sim.duration_s\" = 10.0\n"
                "[grid]\n\"gains.tde_delay_s\" = [0.05, 0.1, 0.2]\n"
                "[grid.gains]\ndelta = [0.1, [0.2, 0.2, 0.1, 0.1]]\n"),
      spec, err))
      << err;
  EXPECT_EQ(spec.mode, SweepMode::kGrid);
  ASSERT_EQ(spec.axes.size(), 2U);
  EXPECT_EQ(spec.axes[0].key, "gains.delta");  // keys in sorted order
  EXPECT_EQ(spec.axes[1].key, "gains.tde_delay_s");
  EXPECT_EQ(auv::sim::sweep_case_count(spec), 6U);
  EXPECT_EQ(spec.fixed_overrides, std::vector<std::string>{"sim.duration_s=10.0"});
  const SweepCase c0 = auv::sim::sweep_case(spec, 0);
  const SweepCase c4 = auv::sim::sweep_case(spec, 4);
  EXPECT_EQ(c0.values, (std::vector<std::string>{"0.1", "0.05"}));
  EXPECT_EQ(c4.values, (std::vector<std::string>{"[0.2, 0.2, 0.1, 0.1]", "0.1"}));
  const std::vector<std::string> o = auv::sim::sweep_case_overrides(spec, c4);
  EXPECT_EQ(o, (std::vector<std::string>{"sim.duration_s=10.0", "gains.delta=[0.2, 0.2, 0.1, 0.1]",
                                         "gains.tde_delay_s=0.1",
                                         "sim.controllers=[\"gsta_tde\", \"tdc\"]"}));
  EXPECT_EQ(auv::sim::validate_sweep_cases(spec, std::nullopt), "");
  EXPECT_EQ(auv::sim::sweep_csv_header(spec),
            "case,gains.delta,gains.tde_delay_s,controller,diverged,"
            "position_rms_after_transient_m,position_rms_after_disturbance_m,"
            "position_max_after_transient_m,force_tv_xyz_n_per_s");
}

TEST(SweepSpec, RandomSampleIsDeterministicInRangeAndIndependentOfN) {
  const std::string body =
      "controllers = [\"gsta_tde\"]\n[random]\nseed = 7\ncases = %N%\n[random.keys]\n"
      "\"model_error.mass\" = {min = 0.7, max = 1.3}\n\"gains.delta\" = [0.2, 0.4, 0.6]\n";
  const auto load = [&](const std::string& n, const std::string& seed) {
    std::string b = body;
    b.replace(b.find("%N%"), 3, n);
    b.replace(b.find("seed = 7"), 8, "seed = " + seed);
    SweepSpec spec;
    std::string err;
    EXPECT_TRUE(auv::sim::load_sweep_spec(spec_file(b), spec, err)) << err;
    return spec;
  };
  const SweepSpec a = load("200", "7");
  const SweepSpec b = load("50", "7");
  const SweepSpec other = load("200", "8");
  EXPECT_EQ(a.mode, SweepMode::kRandom);
  EXPECT_EQ(auv::sim::sweep_case_count(a), 200U);
  std::set<std::string> deltas;
  double lo = 10.0;
  double hi = 0.0;
  int differ = 0;
  for (std::size_t k = 0; k < 200; ++k) {
    const SweepCase ca = auv::sim::sweep_case(a, k);
    EXPECT_EQ(ca.values, auv::sim::sweep_case(a, k).values);  // same seed, same case
    if (k < 50) {
      EXPECT_EQ(ca.values, auv::sim::sweep_case(b, k).values) << k;  // N does not matter
    }
    differ += ca.values != auv::sim::sweep_case(other, k).values ? 1 : 0;
    deltas.insert(ca.values[0]);
    const double m = std::stod(ca.values[1]);
    lo = std::min(lo, m);
    hi = std::max(hi, m);
  }
  EXPECT_EQ(deltas, (std::set<std::string>{"0.2", "0.4", "0.6"}));
  EXPECT_GE(lo, 0.7);
  EXPECT_LE(hi, 1.3);
  EXPECT_LT(lo, 0.75);  // 200 uniform draws cover the range
  EXPECT_GT(hi, 1.25);
  EXPECT_GE(differ, 195);  // another seed, other cases
  EXPECT_EQ(auv::sim::validate_sweep_cases(a, std::nullopt), "");
}

// A range of two TOML integers draws whole numbers in [min, max] (a noise seed per case), and
// every case loads: measurement.noise_seed takes them.
TEST(SweepSpec, IntegerRangeDrawsWholeNumbersForTheNoiseSeed) {
  SweepSpec spec;
  std::string err;
  ASSERT_TRUE(auv::sim::load_sweep_spec(
      spec_file("controllers = [\"gsta_tde\"]\n[set]\n\"measurement.noise\" = true\n"
                "[random]\nseed = 3\ncases = 300\n[random.keys]\n"
                "\"measurement.noise_seed\" = {min = 5, max = 9}\n"
                "\"model_error.mass\" = {min = 0.7, max = 1.3}\n"),
      spec, err))
      << err;
  ASSERT_EQ(spec.axes.size(), 2U);
  EXPECT_TRUE(spec.axes[0].is_integer);  // "measurement.noise_seed" sorts first
  EXPECT_FALSE(spec.axes[1].is_integer);
  std::set<std::string> seeds;
  for (std::size_t k = 0; k < 300; ++k) {
    seeds.insert(auv::sim::sweep_case(spec, k).values[0]);
  }
  EXPECT_EQ(seeds, (std::set<std::string>{"5", "6", "7", "8", "9"}));
  EXPECT_EQ(auv::sim::validate_sweep_cases(spec, std::nullopt), "");
  // One value when min = max; min > max refused.
  ASSERT_TRUE(auv::sim::load_sweep_spec(
      spec_file("controllers = [\"gsta_tde\"]\n[random]\nseed = 1\ncases = 3\n[random.keys]\n"
                "\"measurement.noise_seed\" = {min = -2, max = -2}\n"),
      spec, err));
  EXPECT_EQ(auv::sim::sweep_case(spec, 2).values[0], "-2");
  // (-2 is refused by the scenario loader, naming the key.)
  EXPECT_NE(auv::sim::validate_sweep_cases(spec, std::nullopt).find("measurement.noise_seed"),
            std::string::npos);
  EXPECT_NE(load_error("controllers = [\"gsta_tde\"]\n[random]\nseed = 1\ncases = 3\n"
                       "[random.keys]\n\"measurement.noise_seed\" = {min = 9, max = 5}\n")
                .find("min <= max"),
            std::string::npos);
}

// [tie]: a key that takes a swept key's value in every case (h = Ts; damping error = mass
// error), after the axes in the overrides and in the case's recorded assignments; not a CSV
// column. A tie to an unswept key, of a swept key, or not a string is refused.
TEST(SweepSpec, TieSetsAKeyToASweptValue) {
  SweepSpec spec;
  std::string err;
  ASSERT_TRUE(auv::sim::load_sweep_spec(
      spec_file("controllers = [\"gsta_tde\"]\n[grid]\n\"sim.sample_period_s\" = [0.05, 0.1]\n"
                "\"model_error.mass\" = [0.7, 1.3]\n[tie]\n"
                "\"gains.tde_delay_s\" = \"sim.sample_period_s\"\n"
                "\"model_error.damping\" = \"model_error.mass\"\n"),
      spec, err))
      << err;
  ASSERT_EQ(spec.ties.size(), 2U);
  const SweepCase c1 = auv::sim::sweep_case(spec, 2);  // mass = 1.3, Ts = 0.05
  EXPECT_EQ(auv::sim::sweep_case_overrides(spec, c1),
            (std::vector<std::string>{"model_error.mass=1.3", "sim.sample_period_s=0.05",
                                      "gains.tde_delay_s=0.05", "model_error.damping=1.3",
                                      "sim.controllers=[\"gsta_tde\"]"}));
  EXPECT_EQ(auv::sim::sweep_csv_header(spec).find("damping"), std::string::npos);
  EXPECT_EQ(auv::sim::validate_sweep_cases(spec, std::nullopt), "");
  const std::string grid =
      "controllers = [\"gsta_tde\"]\n[grid]\n\"model_error.mass\" = [0.7, 1.3]\n[tie]\n";
  EXPECT_NE(load_error(grid + "\"model_error.damping\" = \"model_error.k_u\"\n")
                .find("[tie] key 'model_error.damping'"),
            std::string::npos);
  EXPECT_NE(load_error(grid + "\"model_error.mass\" = \"model_error.mass\"\n").find("swept itself"),
            std::string::npos);
  EXPECT_NE(load_error(grid + "\"model_error.damping\" = 1.0\n").find("model_error.damping"),
            std::string::npos);
}

TEST(SweepSpec, BadSpecsAreRefusedNamingTheProblem) {
  const struct {
    std::string body;
    std::string message;
  } cases[] = {
      {"controllers = [\"gsta_tde\"]\n[grid]\n\"gains.delta\" = [0.1]\n[random]\ncases = 2\n",
       "exactly one of [grid]"},
      {"controllers = [\"gsta_tde\"]\n", "exactly one of [grid]"},
      {"controllers = [\"gsta_tde\"]\nfrobnicate = 1\n[grid]\nx = [1]\n",
       "unknown key 'frobnicate'"},
      {"controllers = [\"lqr\"]\n[grid]\n\"gains.delta\" = [0.1]\n", "unknown controller 'lqr'"},
      {"controllers = []\n[grid]\n\"gains.delta\" = [0.1]\n", "key 'controllers'"},
      {"controllers = [\"gsta_tde\"]\n[grid]\n\"gains.delta\" = []\n",
       "'gains.delta': expected a non-empty list"},
      {"controllers = [\"gsta_tde\"]\n[grid]\n\"gains.delta\" = 0.1\n",
       "'gains.delta': expected a non-empty list"},
      {"controllers = [\"gsta_tde\"]\n[grid]\n\"sim.controllers\" = [[\"pid\"]]\n",
       "top-level 'controllers'"},
      {"controllers = [\"gsta_tde\"]\n[grid]\n", "no swept key"},
      {"controllers = [\"gsta_tde\"]\n[random]\ncases = 0\nseed = 1\n[random.keys]\na = [1]\n",
       "'cases'"},
      {"controllers = [\"gsta_tde\"]\n[random]\ncases = 3\n[random.keys]\na = [1]\n", "'seed'"},
      {"controllers = [\"gsta_tde\"]\n[random]\ncases = 3\nseed = 1\ncount = 2\n[random.keys]\na = "
       "[1]\n",
       "unknown key 'count'"},
      {"controllers = [\"gsta_tde\"]\n[random]\ncases = 3\nseed = 1\n[random.keys]\n"
       "\"gains.delta\" = {min = 0.5, max = 0.1}\n",
       "min <= max"},
      {"controllers = [\"gsta_tde\"]\n[grid]\na = [1,2,3,4,5,6,7,8,9,10]\nb = "
       "[1,2,3,4,5,6,7,8,9,10]\n"
       "c = [1,2,3,4,5,6,7,8,9,10]\nd = [1,2,3,4,5,6,7,8,9,10]\ne = [1,2,3,4,5,6,7,8,9,10]\n"
       "f = [1,2,3,4,5,6,7,8,9,10]\ng = [1,2,3,4,5,6,7,8,9,10]\n",
       "expands to 10000000 cases"},
      {"controllers = [\"gsta_tde\"\n", "TOML syntax error"},
  };
  for (const auto& c : cases) {
    const std::string err = load_error(c.body);
    EXPECT_NE(err.find(c.message), std::string::npos) << c.body << "\n-> " << err;
    EXPECT_NE(err.find("spec.toml"), std::string::npos) << err;
  }
  EXPECT_NE(load_error("controllers = [\"gsta_tde\"]\n[grid]\na = [1]\n", false).find("'scenario'"),
            std::string::npos);
  SweepSpec spec;
  std::string err;
  EXPECT_FALSE(auv::sim::load_sweep_spec("/nonexistent/spec.toml", spec, err));
  EXPECT_NE(err.find("/nonexistent/spec.toml"), std::string::npos) << err;
}

// The swept keys and values go through the scenario loader: its messages name the key.
TEST(SweepSpec, CasesTheScenarioLoaderRefusesNameTheCaseAndKey) {
  const auto check = [](const std::string& body, const std::string& message) {
    SweepSpec spec;
    std::string err;
    ASSERT_TRUE(auv::sim::load_sweep_spec(spec_file(body), spec, err)) << err;
    err = auv::sim::validate_sweep_cases(spec, std::nullopt);
    EXPECT_NE(err.find(message), std::string::npos) << err;
  };
  check("controllers = [\"gsta_tde\"]\n[grid]\n\"gains.mu9\" = [1.0]\n",
        "case 0 (gains.mu9=1.0): ");
  check("controllers = [\"gsta_tde\"]\n[grid]\n\"gains.mu9\" = [1.0]\n",
        "key 'gains.mu9' (from --set): unknown key");
  check("controllers = [\"gsta_tde\"]\n[grid]\n\"gains.delta\" = [0.5, 1.5]\n",
        "case 1 (gains.delta=1.5)");
  // h shorter than Ts: control::validate() refuses it, the message names the keys.
  check("controllers = [\"gsta_tde\"]\n[grid]\n\"gains.tde_delay_s\" = [0.1, 0.01]\n",
        "gains.tde_delay_s against sim.sample_period_s");
  check(
      "controllers = [\"gsta_tde\"]\n[set]\n\"plant.nope\" = 1\n[grid]\n\"gains.delta\" = [0.1]\n",
      "key 'plant.nope' (from --set)");
}

// runner = "can": the two config files resolved against the spec's folder, node.* and fw.* keys
// kept for the CAN runner, one input per law with the law last as fw.controller.kind, no
// sim.controllers, and the CAN columns in the header.
TEST(SweepSpec, CanRunnerSpecGivesOneInputPerLawWithNodeAndFwKeys) {
  SweepSpec spec;
  std::string err;
  const std::string path = spec_file(
      "runner = \"can\"\nfw_config = \"fw.toml\"\nnode_config = \"sub/node.toml\"\n"
      "controllers = [\"gsta_tde\", \"nominal_gsta\"]\n[set]\n\"sim.duration_s\" = 8.0\n"
      "[grid]\n\"node.dvl.rate_hz\" = [1.0, 3.0]\n\"fw.navigation.fusion_delay_ms\" = [150.0]\n"
      "[tie]\n\"node.position.rate_hz\" = \"node.dvl.rate_hz\"\n");
  ASSERT_TRUE(auv::sim::load_sweep_spec(path, spec, err)) << err;
  EXPECT_EQ(spec.runner, auv::sim::SweepRunner::kCan);
  const fs::path dir = fs::path(path).parent_path();
  EXPECT_EQ(spec.fw_config_path, (dir / "fw.toml").lexically_normal().string());
  EXPECT_EQ(spec.node_config_path, (dir / "sub/node.toml").lexically_normal().string());
  const auv::sim::CanCaseInput in = auv::sim::can_case_input(
      spec, auv::sim::sweep_case(spec, 1), auv::control::ControllerKind::kNominalGsta);
  EXPECT_EQ(in.scenario_path, fs::path(kBase).lexically_normal().string());
  EXPECT_EQ(in.overrides,
            (std::vector<std::string>{"sim.duration_s=8.0", "fw.navigation.fusion_delay_ms=150.0",
                                      "node.dvl.rate_hz=3.0", "node.position.rate_hz=3.0",
                                      "fw.controller.kind=nominal_gsta"}));
  EXPECT_EQ(auv::sim::sweep_csv_header(spec),
            "case,fw.navigation.fusion_delay_ms,node.dvl.rate_hz,controller,tracking_steps,"
            "firmware_start_s,position_rms_m,position_rms_scripted_m,direct_position_rms_m,ratio,"
            "position_max_m,estimate_position_rms_m,estimate_nees_in_95_share,failsafe,"
            "failsafe_cause,refusals,late_drops,missed_steps,policy_triggers,policy_first_s");
  // Without sitl's runner (sim_host alone) a CAN spec is refused, not run in the direct loop.
  EXPECT_NE(auv::sim::validate_sweep_cases(spec, std::nullopt, nullptr).find("no CAN runner"),
            std::string::npos);
}

// node.* and fw.* keys need the CAN runner, the law is `controllers`, and a CAN spec names both
// config files.
TEST(SweepSpec, CanRunnerKeysAreRefusedWhereTheyCannotApply) {
  EXPECT_NE(load_error("controllers = [\"gsta_tde\"]\n[grid]\n\"node.dvl.rate_hz\" = [1.0]\n")
                .find("key 'node.dvl.rate_hz': node.* and fw.* keys need runner = \"can\""),
            std::string::npos);
  EXPECT_NE(load_error("runner = \"can\"\nfw_config = \"a\"\nnode_config = \"b\"\n"
                       "controllers = [\"gsta_tde\"]\n[grid]\n\"fw.controller.kind\" = [\"tdc\"]\n")
                .find("name the laws with the top-level 'controllers'"),
            std::string::npos);
  EXPECT_NE(load_error("runner = \"can\"\nnode_config = \"b\"\ncontrollers = [\"gsta_tde\"]\n"
                       "[grid]\n\"node.dvl.rate_hz\" = [1.0]\n")
                .find("key 'fw_config': missing"),
            std::string::npos);
  EXPECT_NE(load_error("runner = \"fast\"\ncontrollers = [\"gsta_tde\"]\n[grid]\n"
                       "\"gains.delta\" = [0.1]\n")
                .find("key 'runner'"),
            std::string::npos);
  EXPECT_NE(load_error("node_config = \"b\"\ncontrollers = [\"gsta_tde\"]\n[grid]\n"
                       "\"gains.delta\" = [0.1]\n")
                .find("key 'node_config': only with runner = \"can\""),
            std::string::npos);
}

}  // namespace
