// The auv-sim executable: exit codes and messages for bad input, a results folder for good
// input, and byte-identical outputs (CSV, JSON, MD and PNG plots) for identical inputs.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

const std::string kExe = AUV_SIM_EXE;
const std::string kDir = AUV_SIM_SCENARIO_DIR;

struct Result {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

/// Removes every folder fresh_dir() made when the test binary ends.
class TempDirs : public ::testing::Environment {
 public:
  static std::vector<fs::path>& made() {
    static std::vector<fs::path> dirs;
    return dirs;
  }
  void TearDown() override {
    for (const fs::path& d : made()) {
      std::error_code ec;
      fs::remove_all(d, ec);
    }
  }
};
[[maybe_unused]] ::testing::Environment* const kTempDirs =
    ::testing::AddGlobalTestEnvironment(new TempDirs);

fs::path fresh_dir(const std::string& tag) {
  std::string templ = (fs::temp_directory_path() / ("auv_sim_cli_" + tag + "_XXXXXX")).string();
  const char* made = ::mkdtemp(templ.data());
  EXPECT_NE(made, nullptr);
  TempDirs::made().emplace_back(templ);
  return fs::path(templ);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Result run(const std::string& args) {
  const fs::path log = fresh_dir("log") / "out.txt";
  const std::string cmd = "'" + kExe + "' " + args + " > '" + log.string() + "' 2>&1";
  // NOLINTNEXTLINE(bugprone-command-processor): the test runs the tool as a user's shell would
  const int status = std::system(cmd.c_str());
  Result r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.output = slurp(log);
  return r;
}

const std::string kScenario = kDir + "/spiral_disturbed_ts50.toml";

// A missing scenario file exits with 2 and names the file.
TEST(AuvSimCli, MissingFileExitsTwoNamingIt) {
  const Result r = run("run /nonexistent/dir/nothing.toml --no-plots");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("/nonexistent/dir/nothing.toml"), std::string::npos) << r.output;
}

// An unknown --set key exits with 2 and names the key.
TEST(AuvSimCli, UnknownSetKeyExitsTwoNamingIt) {
  const fs::path out = fresh_dir("badset");
  const Result r =
      run("run '" + kScenario + "' --out '" + out.string() + "' --no-plots --set gains.mu9=1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("gains.mu9"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "metrics.json"));
}

// An unknown controller name or flag exits with 2; no subcommand is a usage error too.
TEST(AuvSimCli, BadControllersAndFlagsExitTwo) {
  EXPECT_EQ(run("run '" + kScenario + "' --no-plots --controllers pid,lqr").exit_code, 2);
  EXPECT_EQ(run("run '" + kScenario + "' --no-plots --frobnicate").exit_code, 2);
  EXPECT_EQ(run("").exit_code, 2);
  EXPECT_EQ(run("run --help").exit_code, 0);
}

// Bad input (docs/simulator.md, "Scenario files"), each exit 2 with a message naming the problem,
// nothing run: an empty scenario (it used to run the defaults and exit 0), durations of 4.4e53 s
// (undefined size_t conversion), 1e300 s (exit 0 with a NaN RMS) and 1e7 s (std::bad_alloc, exit
// 134), a directory, a binary file, invalid UTF-8 in a --set or a --set-file (toml++ never sees
// it), a
// --set-file, a firmware or a node config that is a directory; --help is 0.
TEST(AuvSimCli, BadInputExitsTwoWithTheReason) {
  const fs::path dir = fresh_dir("badinput");
  const fs::path empty = dir / "empty.toml";
  { std::ofstream(empty.string()) << ""; }
  const fs::path binary = dir / "binary.toml";
  {
    // All ten bytes, the NUL too (operator<< of the literal stopped at the NUL).
    constexpr char kBytes[] = "[sim]\n\xFF\xFE\x00\x01";
    std::ofstream(binary.string(), std::ios::binary).write(kBytes, sizeof(kBytes) - 1U);
  }
  const std::string out_dir = " --out '" + (dir / "out").string() + "'";
  const std::string out = " --no-plots" + out_dir;
  const struct {
    std::string args;
    std::string message;
  } cases[] = {
      {"run '" + empty.string() + "'" + out, "key 'sim.duration_s': missing"},
      {"run '" + kScenario + "' --set sim.duration_s=4.4e53" + out, "must be in (0, 3600]"},
      {"run '" + kScenario + "' --set sim.duration_s=1e300" + out, "must be in (0, 3600]"},
      {"run '" + kScenario + "' --set sim.duration_s=1e7" + out, "must be in (0, 3600]"},
      {"run '" + dir.string() + "'" + out, "is a directory"},
      {"run '" + binary.string() + "'" + out, "invalid UTF-8 at byte offset 6"},
      {"run '" + kScenario + "' --set \"$(printf 'description=\\377')\"" + out,
       "--set: invalid UTF-8"},
      {"run '" + kScenario + "' --set-file '" + binary.string() + "'" + out,
       "--set-file " + binary.string() + ": invalid UTF-8 at byte offset 6"},
      {"run '" + kScenario + "' --set-file '" + dir.string() + "'" + out, "is a directory"},
      {"run '" + kScenario + "' --fw-config '" + dir.string() + "'" + out, "is a directory"},
      {"can '" + kScenario + "' --node-config '" + dir.string() + "'" + out_dir, "is a directory"},
      {"can '" + kScenario + "' --set sim.duration_s=1e7" + out_dir, "must be in (0, 3600]"},
      {"can '" + kScenario + "' --clock-offset-s 1e300" + out_dir, "clock-offset-s"},
  };
  for (const auto& c : cases) {
    const Result r = run(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "metrics.json"));
  EXPECT_EQ(run("--help").exit_code, 0);
  EXPECT_EQ(run("can --help").exit_code, 0);
}

// A run writes the results folder with one column group per selected controller.
TEST(AuvSimCli, RunWritesResultsFolderForSelectedControllers) {
  const fs::path out = fresh_dir("run") / "nested" / "res";
  const Result r = run("run '" + kScenario + "' --out '" + out.string() +
                       "' --no-plots --controllers gsta_tde,pid --set sim.duration_s=20");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"timeseries.csv", "metrics.json", "metrics.md", "timing.json"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  EXPECT_FALSE(fs::exists(out / "errors.png"));
  const std::string csv = slurp(out / "timeseries.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  // Every column name ends in its unit.
  EXPECT_EQ(header.rfind("t_s,ref_x_m,ref_y_m,ref_z_m,ref_yaw_rad,gsta_tde_x_m,", 0), 0U) << header;
  EXPECT_NE(header.find(",gsta_tde_e_x_m,"), std::string::npos);
  EXPECT_NE(header.find(",gsta_tde_sigma_yaw_rad_s,"), std::string::npos);
  EXPECT_NE(header.find(",pid_f_r_nm,"), std::string::npos);
  EXPECT_NE(header.find(",gsta_tde_tde_u_n,"), std::string::npos);
  EXPECT_EQ(header.find("nominal_gsta"), std::string::npos);
  std::size_t lines = 0;
  for (const char c : csv) {
    lines += c == '\n' ? 1U : 0U;
  }
  EXPECT_EQ(lines, 1U + 401U);  // header + samples at 0, 0.05, ..., 20 s
}

// Two runs of the same inputs give byte-identical CSV, JSON, MD and PNG files.
TEST(AuvSimCli, SameInputsGiveByteIdenticalOutputs) {
  const fs::path a = fresh_dir("det_a");
  const fs::path b = fresh_dir("det_b");
  const std::string args = "run '" + kScenario + "' --set sim.duration_s=20 --out ";
  const Result ra = run(args + "'" + a.string() + "'");
  ASSERT_EQ(ra.exit_code, 0) << ra.output;
  const Result rb = run(args + "'" + b.string() + "'");
  ASSERT_EQ(rb.exit_code, 0) << rb.output;
  for (const char* f : {"timeseries.csv", "metrics.json", "metrics.md", "path_3d.png", "errors.png",
                        "controls.png"}) {
    const std::string fa = slurp(a / f);
    ASSERT_FALSE(fa.empty()) << f;
    EXPECT_TRUE(fa == slurp(b / f)) << f << " differs between two identical runs";
  }
}

// A python without matplotlib is reported clearly, with exit code 1 and the --no-plots hint.
TEST(AuvSimCli, MissingPlotInterpreterIsAClearError) {
  const fs::path out = fresh_dir("nopy");
  const Result r =
      run("run '" + kScenario + "' --set sim.duration_s=6 --python /nonexistent/python3 --out '" +
          out.string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--no-plots"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(out / "metrics.json"));  // the numbers are written before plotting
}

// Every run states the reference's feasibility on the firmware config's thrusters, in its output
// and in metrics.json; thrusters too small for the reference give a WARNING line.
TEST(AuvSimCli, RunReportsReferenceFeasibility) {
  const fs::path ok = fresh_dir("feas_ok");
  const Result r = run("run '" + kScenario +
                       "' --no-plots --controllers pid --set sim.duration_s=10 "
                       "--out '" +
                       ok.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("reference feasibility (exact tracking through the allocation of "),
            std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("WARNING"), std::string::npos) << r.output;
  const std::string json = slurp(ok / "metrics.json");
  EXPECT_NE(json.find("\"feasibility\": {"), std::string::npos);
  EXPECT_NE(json.find("\"exceeds_capacity\": false"), std::string::npos);
  EXPECT_NE(json.find("\"name\": \"lateral_aft_port\", \"max_thrust_n\": 3000"), std::string::npos);
  EXPECT_NE(slurp(ok / "metrics.md").find("Reference feasibility"), std::string::npos);

  const fs::path small = fresh_dir("feas_small");
  const Result w = run("run '" + kScenario +
                       "' --no-plots --controllers pid --set sim.duration_s=10 "
                       "--fw-config '" AUV_FW_CONFIG_DIR "/auv-fw-realistic.toml' --out '" +
                       small.string() + "'");
  ASSERT_EQ(w.exit_code, 0) << w.output;
  EXPECT_NE(w.output.find("\nWARNING: exact tracking of this reference needs "), std::string::npos)
      << w.output;
  EXPECT_NE(slurp(small / "metrics.json").find("\"exceeds_capacity\": true"), std::string::npos);

  const Result bad = run("run '" + kScenario + "' --no-plots --fw-config /nonexistent/fw.toml");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("/nonexistent/fw.toml"), std::string::npos) << bad.output;
}

}  // namespace
