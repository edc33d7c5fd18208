// `auv-sim sweep`: a case's numbers equal `auv-sim run` with the same --set, a SIGKILLed sweep
// resumes without rerunning a finished case and ends with one row per case and controller, and
// the --emit-jobs list run by GNU parallel gives the same results.csv as the in-process run.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;

const std::string kExe = AUV_SIM_EXE;
const std::string kBase = std::string(AUV_SIM_SCENARIO_DIR) + "/spiral_disturbed_ts50.toml";

fs::path fresh_dir(const std::string& tag) {
  std::string templ = (fs::temp_directory_path() / ("auv_sweep_" + tag + "_XXXXXX")).string();
  EXPECT_NE(::mkdtemp(templ.data()), nullptr);
  return fs::path(templ);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Result {
  int exit_code = -1;
  std::string output;
};

Result sh(const std::string& cmd) {
  const fs::path log = fresh_dir("log") / "out.txt";
  // NOLINTNEXTLINE(bugprone-command-processor): the test runs the tool as a user's shell would
  const int status = std::system((cmd + " > '" + log.string() + "' 2>&1").c_str());
  Result r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.output = slurp(log);
  fs::remove_all(log.parent_path());
  return r;
}

Result sweep(const std::string& args) {
  return sh("'" + kExe + "' sweep " + args);
}

std::string write_spec(const fs::path& dir, const std::string& body) {
  const fs::path p = dir / "spec.toml";
  std::ofstream(p) << "scenario = \"" << kBase << "\"\n" << body;
  return p.string();
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    out.push_back(l);
  }
  return out;
}

std::vector<std::string> split(const std::string& row) {
  std::vector<std::string> out;
  std::string cur;
  for (const char c : row) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

/// The values after each `"key": ` in metrics.json, in file order (one per controller).
std::vector<std::string> json_values(const std::string& text, const std::string& key) {
  std::vector<std::string> out;
  const std::string tag = "\"" + key + "\": ";
  for (std::size_t p = text.find(tag); p != std::string::npos; p = text.find(tag, p + 1)) {
    const std::size_t b = p + tag.size();
    out.push_back(text.substr(b, text.find_first_of(",}", b) - b));
  }
  return out;
}

/// (case, controller) -> row count of a results.csv body.
std::map<std::pair<std::string, std::string>, int> row_counts(const std::vector<std::string>& rows,
                                                              const std::size_t controller_col) {
  std::map<std::pair<std::string, std::string>, int> n;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const std::vector<std::string> f = split(rows[i]);
    ++n[{f[0], f.at(controller_col)}];
  }
  return n;
}

const char* const kSmallGrid =
    "controllers = [\"gsta_tde\", \"nominal_gsta\", \"tdc\"]\n"
    "[set]\n\"sim.duration_s\" = 8.0\n\"disturbance.start_s\" = 4.0\n"
    "[grid]\n\"gains.tde_delay_s\" = [0.05, 0.2]\n\"gains.delta\" = [0.1, 0.4]\n"
    "\"model_error.mass\" = [0.8, 1.3]\n";

// Every case's row equals `auv-sim run BASE --set <the case's overrides>` to metrics.json's
// printed precision (%.9g); the case JSON holds the overrides and the metrics per controller.
TEST(AuvSimSweep, CaseRowsEqualAuvSimRunWithTheSameSet) {
  const fs::path dir = fresh_dir("equal");
  const std::string spec = write_spec(dir, kSmallGrid);
  const Result r = sweep("'" + spec + "' --out '" + (dir / "out").string() + "' --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("8/8 cases done"), std::string::npos) << r.output;
  const std::vector<std::string> rows = lines(slurp(dir / "out/results.csv"));
  ASSERT_EQ(rows.size(), 1U + 8U * 3U);
  EXPECT_EQ(rows[0],
            "case,gains.delta,gains.tde_delay_s,model_error.mass,controller,diverged,"
            "position_rms_after_transient_m,position_rms_after_disturbance_m,"
            "position_max_after_transient_m,force_tv_xyz_n_per_s");
  for (const std::size_t k : {std::size_t{0}, std::size_t{5}, std::size_t{7}}) {
    const std::string json = slurp(dir / ("out/cases/" + std::to_string(k) + ".json"));
    const std::vector<std::string> f = split(rows[1 + 3 * k]);
    ASSERT_EQ(f[0], std::to_string(k));
    const std::string sets =
        " --set sim.duration_s=8.0 --set disturbance.start_s=4.0 --set gains.delta=" + f[1] +
        " --set gains.tde_delay_s=" + f[2] + " --set model_error.mass=" + f[3];
    EXPECT_NE(json.find("\"overrides\": [\"gains.delta=" + f[1] + "\", \"gains.tde_delay_s=" +
                        f[2] + "\", \"model_error.mass=" + f[3] + "\"]"),
              std::string::npos)
        << json;
    const fs::path run_dir = dir / ("run" + std::to_string(k));
    const Result rr = sh("'" + kExe + "' run '" + kBase + "' --no-plots --controllers " +
                         "gsta_tde,nominal_gsta,tdc --out '" + run_dir.string() + "'" + sets);
    ASSERT_EQ(rr.exit_code, 0) << rr.output;
    const std::string metrics = slurp(run_dir / "metrics.json");
    const std::vector<std::string> rms = json_values(metrics, "rms_after_transient");
    const std::vector<std::string> rms_d = json_values(metrics, "rms_after_disturbance");
    const std::vector<std::string> max_t = json_values(metrics, "max_after_transient");
    const std::vector<std::string> tv = json_values(metrics, "control_tv_per_s");
    std::vector<std::string> names = json_values(metrics, "name");  // thrusters', then ours
    ASSERT_GE(names.size(), 3U);
    names.erase(names.begin(), names.end() - 3);
    ASSERT_EQ(rms.size(), 3U);
    ASSERT_EQ(tv.size(), 12U);  // 4 axes x 3 controllers
    for (std::size_t c = 0; c < 3; ++c) {
      const std::vector<std::string> g = split(rows[1 + 3 * k + c]);
      EXPECT_EQ("\"" + g[4] + "\"", names[c]);
      EXPECT_EQ(g[5], "0");
      EXPECT_EQ(g[6], rms[c]) << "case " << k << " " << g[4];
      EXPECT_EQ(g[7], rms_d[c]);
      EXPECT_EQ(g[8], max_t[c]);
      EXPECT_NE(json.find("\"position_rms_after_transient_m\": " + rms[c]), std::string::npos);
      // force TV = x + y + z (docs/results.md); metrics.json prints each axis at %.9g
      const double tv_xyz =
          std::stod(tv[4 * c]) + std::stod(tv[4 * c + 1]) + std::stod(tv[4 * c + 2]);
      EXPECT_NEAR(std::stod(g[9]), tv_xyz, 1e-7 * tv_xyz);
    }
  }
  fs::remove_all(dir);
}

// docs/results.md, "Maps and Monte Carlo": a case with the direct loop's sensor noise, an integer
// seed drawn per case and a [tie] (h = Ts) equals `auv-sim run` with the same --set, ties included,
// and the noise is really on (the ideal run differs).
TEST(AuvSimSweep, NoisyTiedCaseEqualsAuvSimRun) {
  const fs::path dir = fresh_dir("noise");
  const std::string spec = write_spec(
      dir,
      "controllers = [\"gsta_tde\", \"nominal_gsta\"]\n[set]\n\"sim.duration_s\" = 8.0\n"
      "\"disturbance.start_s\" = 4.0\n\"measurement.noise\" = true\n[random]\ncases = 3\n"
      "seed = 2\n[random.keys]\n\"measurement.noise_seed\" = {min = 1, max = 1000000}\n"
      "\"sim.sample_period_s\" = [0.05, 0.1]\n[tie]\n\"gains.tde_delay_s\" = "
      "\"sim.sample_period_s\"\n");
  const Result r = sweep("'" + spec + "' --out '" + (dir / "out").string() + "' --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<std::string> rows = lines(slurp(dir / "out/results.csv"));
  ASSERT_EQ(rows.size(), 1U + 3U * 2U);
  EXPECT_EQ(rows[0].rfind("case,measurement.noise_seed,sim.sample_period_s,controller,", 0), 0U)
      << rows[0];
  const std::vector<std::string> f = split(rows[3]);  // case 1, gsta_tde
  ASSERT_EQ(f[0], "1");
  EXPECT_EQ(f[1].find_first_not_of("0123456789"), std::string::npos) << f[1];
  const std::string json = slurp(dir / "out/cases/1.json");
  EXPECT_NE(json.find("\"gains.tde_delay_s=" + f[2] + "\""), std::string::npos) << json;
  const std::string sets =
      " --set sim.duration_s=8.0 --set disturbance.start_s=4.0"
      " --set sim.sample_period_s=" +
      f[2] + " --set gains.tde_delay_s=" + f[2];
  for (const bool noise : {true, false}) {
    const fs::path run_dir = dir / (noise ? "noisy" : "ideal");
    const std::string noise_sets =
        noise ? " --set measurement.noise=true --set measurement.noise_seed=" + f[1] : "";
    const Result rr =
        sh("'" + kExe + "' run '" + kBase + "' --no-plots --controllers gsta_tde,nominal_gsta" +
           " --out '" + run_dir.string() + "'" + sets + noise_sets);
    ASSERT_EQ(rr.exit_code, 0) << rr.output;
    const std::vector<std::string> rms =
        json_values(slurp(run_dir / "metrics.json"), "rms_after_transient");
    ASSERT_EQ(rms.size(), 2U);
    if (noise) {
      EXPECT_EQ(f[5], rms[0]);
    } else {
      EXPECT_NE(f[5], rms[0]);
    }
  }
  fs::remove_all(dir);
}

TEST(AuvSimSweep, BadSpecKeyOrCaseExitsTwo) {
  const fs::path dir = fresh_dir("bad");
  const std::string bad_key =
      write_spec(dir, "controllers = [\"gsta_tde\"]\n[grid]\n\"gains.mu9\" = [1.0, 2.0]\n");
  Result r = sweep("'" + bad_key + "' --out '" + (dir / "out").string() + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("key 'gains.mu9' (from --set): unknown key"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));  // nothing ran
  const std::string spec = write_spec(dir, kSmallGrid);
  r = sweep("'" + spec + "' --out '" + (dir / "out").string() + "' --case 8");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("cases 0..7"), std::string::npos) << r.output;
  EXPECT_EQ(sweep("'" + spec + "' --jobs 0").exit_code, 2);
  EXPECT_EQ(sweep("/nonexistent/spec.toml").exit_code, 2);
  fs::remove_all(dir);
}

struct FileId {
  ino_t inode = 0;
  long long mtime_ns = 0;
  bool operator==(const FileId& o) const { return inode == o.inode && mtime_ns == o.mtime_ns; }
};

std::map<std::string, FileId> case_files(const fs::path& dir) {
  std::map<std::string, FileId> out;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 5 && name.substr(name.size() - 5) == ".json") {
      struct stat st {};
      ::stat(e.path().c_str(), &st);
      out[name] = {st.st_ino,
                   static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec};
    }
  }
  return out;
}

// A real SIGKILL mid-sweep: the resumed run skips every complete case (their files are not
// rewritten), ignores a half-written temp file and a torn last CSV row, and ends with exactly one
// row per case and controller, equal to an uninterrupted run's table.
TEST(AuvSimSweep, ResumesAfterSigkillWithoutRerunningFinishedCases) {
  const fs::path dir = fresh_dir("resume");
  const std::string spec = write_spec(
      dir,
      "controllers = [\"gsta_tde\", \"nominal_gsta\"]\n[set]\n\"sim.duration_s\" = 10.0\n"
      "[random]\ncases = 1000\nseed = 3\n[random.keys]\n\"gains.delta\" = {min = 0.1, max = 0.6}\n"
      "\"model_error.mass\" = {min = 0.7, max = 1.3}\n");
  const fs::path out = dir / "out";
  std::vector<std::string> args = {kExe,         "sweep",  spec, "--out",
                                   out.string(), "--jobs", "1",  "--quiet"};
  std::vector<char*> argv;
  argv.reserve(args.size() + 1U);
  for (std::string& a : args) {
    argv.push_back(a.data());
  }
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, kExe.c_str(), &fa, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::size_t seen = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    std::error_code ec;
    seen = 0;
    for (const auto& e : fs::directory_iterator(out / "cases", ec)) {
      seen += e.path().extension() == ".json" ? 1U : 0U;
    }
    if (seen >= 20) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the sweep ended before the kill (" << seen << " cases)";
  const std::map<std::string, FileId> before = case_files(out / "cases");
  ASSERT_GE(before.size(), 20U);
  ASSERT_LT(before.size(), 1000U);
  // What a kill in the middle of a write leaves: a temp file and a torn row.
  std::ofstream(out / "cases/999.json.tmp-1-0") << "{\n  \"sweep\": \"spec\",\n  \"case\": 99";
  std::ofstream(out / "results.csv", std::ios::app) << "999,0.3";
  const std::vector<std::string> killed_rows = lines(slurp(out / "results.csv"));
  EXPECT_LE(killed_rows.size(), 2U + 2U * before.size());
  // Rows were streamed and flushed as cases finished (at most the last case's are missing).
  EXPECT_GE(killed_rows.size(), 1U + 2U * (before.size() - 1U));

  const Result r = sweep("'" + spec + "' --out '" + out.string() + "' --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string expect = "1000 cases (" + std::to_string(1000 - before.size()) + " run now, " +
                             std::to_string(before.size()) + " already complete)";
  EXPECT_NE(r.output.find(expect), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(" + std::to_string(before.size()) + " resumed)"), std::string::npos);
  const std::map<std::string, FileId> after = case_files(out / "cases");
  EXPECT_EQ(after.size(), 1000U);
  for (const auto& [name, id] : before) {
    EXPECT_TRUE(after.at(name) == id) << name << " was rewritten";
  }
  const std::vector<std::string> rows = lines(slurp(out / "results.csv"));
  ASSERT_EQ(rows.size(), 1U + 2000U);
  const auto counts = row_counts(rows, 3);  // case, delta, mass, controller
  EXPECT_EQ(counts.size(), 2000U);
  for (const auto& [key, n] : counts) {
    EXPECT_EQ(n, 1) << key.first << " " << key.second;
  }
  // The same table as an uninterrupted run.
  const Result clean = sweep("'" + spec + "' --out '" + (dir / "clean").string() + "' --quiet");
  ASSERT_EQ(clean.exit_code, 0) << clean.output;
  EXPECT_EQ(slurp(out / "results.csv"), slurp(dir / "clean/results.csv"));
  // A spec that no longer matches the folder is refused, not mixed in.
  const std::string other = write_spec(
      dir,
      "controllers = [\"gsta_tde\", \"nominal_gsta\"]\n[set]\n\"sim.duration_s\" = 10.0\n"
      "[random]\ncases = 1000\nseed = 4\n[random.keys]\n\"gains.delta\" = {min = 0.1, max = 0.6}\n"
      "\"model_error.mass\" = {min = 0.7, max = 1.3}\n");
  const Result mixed = sweep("'" + other + "' --out '" + out.string() + "' --quiet");
  EXPECT_EQ(mixed.exit_code, 1);
  EXPECT_NE(mixed.output.find("written by another sweep spec"), std::string::npos) << mixed.output;
  fs::remove_all(dir);
}

// --emit-jobs writes one `auv-sim sweep SPEC --out DIR --case K` per case, into a folder it
// creates (as the documented `--out /shared/sw --emit-jobs /shared/sw/jobs.txt` on a fresh
// share); GNU parallel runs it unchanged, and a final sweep over the same folder runs nothing and
// writes the same results.csv as the in-process run.
TEST(AuvSimSweep, JobListRunsUnderGnuParallelWithTheSameResults) {
  ASSERT_EQ(sh("command -v parallel").exit_code, 0)
      << "GNU parallel is missing: run toolchain/setup-host.sh (Debian package 'parallel')";
  const fs::path dir = fresh_dir("parallel");
  const std::string spec = write_spec(dir, kSmallGrid);
  const fs::path out = dir / "shared/sw";
  const fs::path jobs = out / "jobs.txt";
  ASSERT_FALSE(fs::exists(dir / "shared"));
  Result r =
      sweep("'" + spec + "' --out '" + out.string() + "' --emit-jobs '" + jobs.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::is_directory(out));
  EXPECT_NE(r.output.find("sbatch --wait --array=0-7 "), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "cases"));  // emitting runs nothing
  const std::vector<std::string> job_lines = lines(slurp(jobs));
  ASSERT_EQ(job_lines.size(), 8U);
  EXPECT_EQ(job_lines[3],
            "'" + kExe + "' sweep '" + spec + "' --out '" + out.string() + "' --quiet --case 3");
  r = sh("cd / && parallel --will-cite -j2 < '" + jobs.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(case_files(out / "cases").size(), 8U);
  EXPECT_FALSE(fs::exists(out / "results.csv"));  // --case leaves the table to the final run
  // A job run again finds its case complete and does not rewrite it.
  const auto ids = case_files(out / "cases");
  r = sh(job_lines[5]);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(case_files(out / "cases") == ids);
  r = sweep("'" + spec + "' --out '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("8 cases (0 run now, 8 already complete)"), std::string::npos)
      << r.output;
  r = sweep("'" + spec + "' --out '" + (dir / "inproc").string() + "' --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(slurp(out / "results.csv"), slurp(dir / "inproc/results.csv"));
  EXPECT_EQ(lines(slurp(out / "results.csv")).size(), 1U + 8U * 3U);
  fs::remove_all(dir);
}

// runner = "can" through the command line: the job list runs each case through the firmware
// (one `--case K` per line), the final run builds the same results.csv as the in-process sweep
// on two threads, and a CAN key the node config does not know exits 2 naming the case and key.
TEST(AuvSimSweep, CanRunnerJobListGivesTheSameTableAsTwoThreads) {
#ifndef AUV_SIM_HAVE_CAN_NODE
  GTEST_SKIP() << "built without sim_host/can_node: auv-sim has no CAN runner";
#endif
  const fs::path dir = fresh_dir("can");
  const std::string head = std::string("runner = \"can\"\nfw_config = \"") + AUV_FW_CONFIG +
                           "\"\nnode_config = \"" + AUV_NODE_CONFIG +
                           "\"\ncontrollers = [\"gsta_tde\"]\n[set]\n\"sim.duration_s\" = 8.0\n";
  const std::string spec = write_spec(dir, head +
                                               "[grid]\n\"node.dvl.rate_hz\" = [1.0, 5.0]\n"
                                               "\"fw.navigation.fusion_delay_ms\" = [400.0]\n");
  const fs::path jobs = dir / "jobs.txt";
  const fs::path out = dir / "out";
  Result r =
      sweep("'" + spec + "' --out '" + out.string() + "' --emit-jobs '" + jobs.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<std::string> job_lines = lines(slurp(jobs));
  ASSERT_EQ(job_lines.size(), 2U);
  for (const std::string& j : job_lines) {
    r = sh(j);
    ASSERT_EQ(r.exit_code, 0) << j << ": " << r.output;
  }
  r = sweep("'" + spec + "' --out '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 cases (0 run now, 2 already complete)"), std::string::npos)
      << r.output;
  r = sweep("'" + spec + "' --out '" + (dir / "inproc").string() + "' --quiet --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(slurp(out / "results.csv"), slurp(dir / "inproc/results.csv"));
  const std::vector<std::string> rows = lines(slurp(out / "results.csv"));
  ASSERT_EQ(rows.size(), 3U);
  EXPECT_EQ(rows[0].rfind("case,fw.navigation.fusion_delay_ms,node.dvl.rate_hz,controller,"
                          "tracking_steps,firmware_start_s,position_rms_m,",
                          0),
            0U)
      << rows[0];
  r = sweep("'" + write_spec(dir, head + "[grid]\n\"node.dvl.bogus_hz\" = [1.0]\n") + "' --out '" +
            (dir / "bad").string() + "'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("case 0 (node.dvl.bogus_hz=1.0)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("dvl.bogus_hz is not a known field"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

// The shipped specs load and expand: the example grid runs; the 1,000-case spec has 1,000 cases
// that all pass the scenario loader (emitting its job list checks every case).
TEST(AuvSimSweep, ShippedSpecsAreValid) {
  const fs::path dir = fresh_dir("shipped");
  const std::string sweeps = AUV_SIM_SWEEP_DIR;
  Result r = sweep("'" + sweeps + "/spiral_1000.toml' --out '" + (dir / "o").string() +
                   "' --emit-jobs '" + (dir / "jobs.txt").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(lines(slurp(dir / "jobs.txt")).size(), 1000U);
  r = sweep("'" + sweeps + "/example_random.toml' --out '" + (dir / "r").string() +
            "' --emit-jobs '" + (dir / "jobs_r.txt").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(lines(slurp(dir / "jobs_r.txt")).size(), 20U);
  // The maps and Monte Carlo samples (docs/results.md, "Maps and Monte Carlo").
  for (const auto& [name, n] : {
           std::pair{"map_h_delta", 100U},
           {"map_ts_model_error", 81U},
           {"monte_carlo", 300U},
           {"monte_carlo_tde_region", 300U},
           // The Monte Carlo samples `auv-gains tune` scores candidates on (docs/control.md).
           {"tune_ts50", 60U},
           {"tune_ts100", 60U},
#ifdef AUV_SIM_HAVE_CAN_NODE
           // docs/firmware.md, "The envelope: off the tuning point": the envelope over CAN (runner
           // = "can").
           {"envelope_can", 1080U},
           {"envelope_can_notelemetry", 1080U},
           {"envelope_can_laws", 30U},
#endif
       }) {
    r = sweep("'" + sweeps + "/" + name + ".toml' --out '" + (dir / name).string() +
              "' --emit-jobs '" + (dir / (std::string(name) + ".txt")).string() + "'");
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.output;
    EXPECT_EQ(lines(slurp(dir / (std::string(name) + ".txt"))).size(), n) << name;
  }
  r = sweep("'" + sweeps + "/example_grid.toml' --out '" + (dir / "g").string() + "' --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(lines(slurp(dir / "g/results.csv")).size(), 1U + 9U * 2U);
  fs::remove_all(dir);
}

}  // namespace
