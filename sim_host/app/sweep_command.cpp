#include "sweep_command.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "auv/sim/sweep.hpp"

namespace auv::sim::app {

namespace {

struct SweepCliOptions {
  const CanCaseRunner* can = nullptr;
  std::string spec;
  std::string out_dir;
  unsigned jobs = 0;
  std::string emit_jobs;
  long long only_case = -1;
  bool quiet = false;
};

/// `s` single-quoted for a POSIX shell.
std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (const char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string self_exe() {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("auv-sim") : p.string();
}

std::string absolute(const std::string& p) {
  std::error_code ec;
  const std::filesystem::path a = std::filesystem::absolute(p, ec);
  return ec ? p : a.lexically_normal().string();
}

/// Creates `path` and its parents (nothing for ""). false with a message on stderr naming the
/// option and the folder.
bool make_folder(const char* option, const std::filesystem::path& path) {
  if (path.empty())
    return true;
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) {
    std::fprintf(stderr, "auv-sim sweep: %s: cannot create the folder %s: %s\n", option,
                 path.string().c_str(), ec.message().c_str());
    return false;
  }
  return true;
}

int emit_jobs(const SweepSpec& spec, const SweepCliOptions& opt, const std::string& dir) {
  // The list's folder and the results folder are created here: on a cluster both are on the
  // shared file system, and the jobs must find DIR before the first of them runs.
  if (!make_folder("--emit-jobs", std::filesystem::path(opt.emit_jobs).parent_path()) ||
      !make_folder("--out", dir))
    return 1;
  std::FILE* f = std::fopen(opt.emit_jobs.c_str(), "wb");
  if (f == nullptr) {
    std::fprintf(stderr, "auv-sim sweep: --emit-jobs %s: cannot open for writing\n",
                 opt.emit_jobs.c_str());
    return 1;
  }
  const std::string prefix = shell_quote(self_exe()) + " sweep " + shell_quote(absolute(opt.spec)) +
                             " --out " + shell_quote(absolute(dir)) + " --quiet --case ";
  const std::size_t n = sweep_case_count(spec);
  for (std::size_t k = 0; k < n; ++k) {
    std::fprintf(f, "%s%zu\n", prefix.c_str(), k);
  }
  if (std::fclose(f) != 0) {
    std::fprintf(stderr, "auv-sim sweep: --emit-jobs %s: write error\n", opt.emit_jobs.c_str());
    return 1;
  }
  std::printf(
      "wrote %zu jobs to %s (line K+1 runs case K)\n"
      "  run them: parallel -j2 < %s   (or --sshlogin ...)\n"
      "       or:  sbatch --wait --array=0-%zu sim_host/sweeps/sweep_array.sbatch %s\n"
      "  then:     auv-sim sweep %s --out %s   (builds results.csv)\n",
      n, opt.emit_jobs.c_str(), opt.emit_jobs.c_str(), n == 0 ? 0 : n - 1,
      absolute(opt.emit_jobs).c_str(), opt.spec.c_str(), dir.c_str());
  return 0;
}

int run(const SweepCliOptions& opt) {
  SweepSpec spec;
  std::string err;
  if (!load_sweep_spec(opt.spec, spec, err)) {
    std::fprintf(stderr, "auv-sim sweep: %s\n", err.c_str());
    return 2;
  }
  const std::size_t n = sweep_case_count(spec);
  const std::string dir = opt.out_dir.empty() ? "results/sweep-" + spec.name : opt.out_dir;
  std::optional<std::size_t> only;
  if (opt.only_case >= 0) {
    if (static_cast<unsigned long long>(opt.only_case) >= n) {
      std::fprintf(stderr, "auv-sim sweep: --case %lld: the spec has cases 0..%zu\n", opt.only_case,
                   n - 1);
      return 2;
    }
    only = static_cast<std::size_t>(opt.only_case);
  }
  if (!opt.emit_jobs.empty() && only) {
    std::fprintf(stderr, "auv-sim sweep: --emit-jobs and --case exclude each other\n");
    return 2;
  }
  // Every case is loaded once up front: a bad key or value exits 2 before anything runs.
  if (const std::string e = validate_sweep_cases(spec, only, opt.can); !e.empty()) {
    std::fprintf(stderr, "auv-sim sweep: %s: %s\n", opt.spec.c_str(), e.c_str());
    return 2;
  }
  if (!opt.emit_jobs.empty()) {
    return emit_jobs(spec, opt, dir);
  }
  SweepOptions so;
  so.out_dir = dir;
  so.jobs = opt.jobs > 0 ? opt.jobs : std::max(1U, std::thread::hardware_concurrency());
  so.only_case = only;
  so.progress = !opt.quiet;
  so.can = opt.can;
  if (!only && !opt.quiet) {
    std::fprintf(stderr, "auv-sim sweep: %s: %zu cases x %zu controllers, %u threads, into %s/\n",
                 spec.name.c_str(), n, spec.controllers.size(), so.jobs, dir.c_str());
  }
  SweepSummary summary;
  if (const std::string e = run_sweep(spec, so, summary); !e.empty()) {
    std::fprintf(stderr, "auv-sim sweep: %s\n", e.c_str());
    return 1;
  }
  if (only) {
    if (!opt.quiet) {
      std::printf("case %zu: %s %s/cases/%zu.json\n", *only,
                  summary.ran == 1 ? "wrote" : "already complete in", dir.c_str(), *only);
    }
    return 0;
  }
  const double per_case = summary.ran > 0 ? summary.wall_s * static_cast<double>(so.jobs) /
                                                static_cast<double>(summary.ran)
                                          : 0.0;
  std::printf(
      "%s: %zu cases (%zu run now, %zu already complete) in %.2f s wall, %.1f ms per case per "
      "thread; wrote %s/results.csv\n",
      spec.name.c_str(), summary.total, summary.ran, summary.skipped, summary.wall_s,
      per_case * 1e3, dir.c_str());
  return 0;
}

}  // namespace

void add_sweep_command(CLI::App& app, int* exit_code, const CanCaseRunner* can) {
  auto opt = std::make_shared<SweepCliOptions>();
  opt->can = can;
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Run a grid or random sample of scenario cases (sweep spec TOML, docs/simulator.md "
      "\"Sweeps\"), in the direct loop or (runner = \"can\") through the firmware over CAN: "
      "DIR/cases/K.json per case and DIR/results.csv; resumable");
  cmd->add_option("spec", opt->spec, "Sweep spec (TOML), e.g. sim_host/sweeps/example_grid.toml")
      ->required();
  cmd->add_option("--out", opt->out_dir, "Results folder (default results/sweep-<spec-name>)");
  cmd->add_option("--jobs", opt->jobs, "Worker threads (default: hardware concurrency)")
      ->check(CLI::Range(1U, 1024U));
  cmd->add_option("--emit-jobs", opt->emit_jobs,
                  "Write one shell command per case (`auv-sim sweep SPEC --out DIR --case K`) to "
                  "FILE for GNU parallel or a Slurm job array, and run nothing");
  cmd->add_option("--case", opt->only_case,
                  "Run case K alone into DIR/cases/K.json (results.csv is left to a final run "
                  "without --case)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", opt->quiet, "No progress lines on stderr");
  cmd->callback([opt, exit_code]() { *exit_code = run(*opt); });
}

}  // namespace auv::sim::app
