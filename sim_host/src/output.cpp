#include "auv/sim/output.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "auv/protocol/text_codec.hpp"

namespace auv::sim {

namespace {

using control::Vec4;
using proto::json_escape;

constexpr const char* kAxis[4] = {"x", "y", "z", "yaw"};
// timeseries.csv column suffixes: axis and unit.
constexpr const char* kPoseUnits[4] = {"x_m", "y_m", "z_m", "yaw_rad"};
constexpr const char* kBodyVelUnits[4] = {"u_m_s", "v_m_s", "w_m_s", "r_rad_s"};
constexpr const char* kSigmaUnits[4] = {"x_m_s", "y_m_s", "z_m_s", "yaw_rad_s"};
constexpr const char* kForceUnits[4] = {"u_n", "v_n", "w_n", "r_nm"};
constexpr const char* kErrUnit[4] = {"m", "m", "m", "rad"};
constexpr const char* kForceUnit[4] = {"N", "N", "N", "N m"};

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f != nullptr) {
      std::fclose(f);
    }
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

std::string open_error(const std::string& path) {
  return path + ": cannot open for writing: " + std::strerror(errno);
}

/// Flushes and closes, reporting write errors (disk full, ...).
std::string finish(File& f, const std::string& path) {
  const bool had_error = std::ferror(f.get()) != 0;
  const int rc = std::fclose(f.release());
  if (had_error || rc != 0) {
    return path + ": write error";
  }
  return {};
}

/// A comma, then csv_num(v).
void put_csv(std::FILE* f, const double v) {
  std::fputc(',', f);
  std::fputs(csv_num(v).c_str(), f);
}

/// `v` with `digits` significant digits ("%.*g"), or `non_finite` for NaN and inf: json_num(),
/// csv_num() and md_num() differ only in these two.
std::string number_text(const double v, const int digits, const char* non_finite) {
  if (!std::isfinite(v)) {
    return non_finite;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// A Markdown table's number: 4 significant digits, "n/a" for NaN and inf.
std::string md_num(const double v) {
  return number_text(v, 4, "n/a");
}

std::string name_of(const control::ControllerKind k) {
  return std::string(control::to_string(k));
}

}  // namespace

std::string json_num(const double v) {
  return number_text(v, 9, "null");
}

std::string csv_num(const double v) {
  return number_text(v, 9, "nan");
}

namespace {

/// The time series' header line: t_s, the reference pose, then per controller (in run order) its
/// pose, body velocity, error, sliding variable, force and TDE estimate, every name with its unit.
void put_timeseries_header(std::FILE* out, const ScenarioRun& run) {
  std::fputs("t_s", out);
  for (const char* a : kPoseUnits) {
    std::fprintf(out, ",ref_%s", a);
  }
  for (const ControllerRun& cr : run.runs) {
    const std::string n = name_of(cr.kind);
    const auto put = [&](const char* infix, const auto& units) {
      for (const char* a : units) {
        std::fprintf(out, ",%s_%s%s", n.c_str(), infix, a);
      }
    };
    put("", kPoseUnits);
    put("", kBodyVelUnits);
    put("e_", kPoseUnits);
    put("sigma_", kSigmaUnits);
    put("f_", kForceUnits);
    put("tde_", kForceUnits);
  }
  std::fputc('\n', out);
}

/// Line k of the time series, the columns in put_timeseries_header()'s order.
void put_timeseries_row(std::FILE* out, const ScenarioRun& run, std::size_t k) {
  std::fprintf(out, "%.9g", run.time_s[k]);
  for (Eigen::Index i = 0; i < 4; ++i) {
    put_csv(out, run.reference[k].pos[i]);
  }
  for (const ControllerRun& cr : run.runs) {
    const StepRecord& r = cr.steps[k];
    for (const Vec4* v : {&r.truth.pose, &r.truth.body_vel, &r.error, &r.sigma, &r.force, &r.tde}) {
      for (Eigen::Index i = 0; i < 4; ++i) {
        put_csv(out, (*v)[i]);
      }
    }
  }
  std::fputc('\n', out);
}

}  // namespace

std::string write_timeseries_csv(const std::string& path, const ScenarioConfig& scenario,
                                 const ScenarioRun& run) {
  (void)scenario;
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) {
    return open_error(path);
  }
  // Every column name ends in its unit (docs/simulator.md, "Outputs").
  put_timeseries_header(f.get(), run);
  for (std::size_t k = 0; k < run.time_s.size(); ++k) {
    put_timeseries_row(f.get(), run, k);
  }
  return finish(f, path);
}

std::string write_metrics_json(const std::string& path, const ScenarioConfig& scenario,
                               const std::vector<ControllerMetrics>& metrics,
                               const FeasibilityReport* feasibility) {
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) {
    return open_error(path);
  }
  std::FILE* out = f.get();
  const ScenarioConfig& s = scenario;
  std::fprintf(out, "{\n  \"scenario\": \"%s\",\n", json_escape(s.name).c_str());
  std::fprintf(out, "  \"description\": \"%s\",\n", json_escape(s.description).c_str());
  std::fprintf(out, "  \"duration_s\": %s,\n", json_num(s.sim.duration_s).c_str());
  std::fprintf(out, "  \"sample_period_s\": %s,\n", json_num(s.sim.sample_period_s).c_str());
  std::fprintf(out, "  \"inner_step_max_s\": %s,\n", json_num(s.sim.inner_step_max_s).c_str());
  std::fprintf(out, "  \"tde_delay_s\": %s,\n", json_num(s.controller.tde_delay_s).c_str());
  std::fprintf(out, "  \"transient_s\": %s,\n", json_num(s.sim.transient_s).c_str());
  std::fprintf(out, "  \"disturbance_start_s\": %s,\n",
               s.disturbance.enabled ? json_num(s.disturbance.start_s).c_str() : "null");
  if (feasibility != nullptr) {
    std::fprintf(out, "  \"feasibility\": %s,\n", feasibility_json(*feasibility, 2).c_str());
  }
  std::fputs("  \"controllers\": [\n", out);
  for (std::size_t c = 0; c < metrics.size(); ++c) {
    const ControllerMetrics& m = metrics[c];
    std::fprintf(out, "    {\n      \"name\": \"%s\",\n", name_of(m.kind).c_str());
    std::fprintf(out, "      \"diverged\": %s,\n", m.diverged ? "true" : "false");
    std::fprintf(out, "      \"diverged_at_s\": %s,\n",
                 m.diverged ? json_num(m.diverged_at_s).c_str() : "null");
    std::fprintf(out, "      \"invalid_outputs\": %llu,\n",
                 static_cast<unsigned long long>(m.invalid_outputs));
    std::fprintf(out,
                 "      \"position_error_m\": {\"rms_after_transient\": %s, "
                 "\"max_after_transient\": %s, \"rms_after_disturbance\": %s, "
                 "\"max_after_disturbance\": %s},\n",
                 json_num(m.position_rms_after_transient_m).c_str(),
                 json_num(m.position_max_after_transient_m).c_str(),
                 json_num(m.position_rms_after_disturbance_m).c_str(),
                 json_num(m.position_max_after_disturbance_m).c_str());
    std::fputs("      \"axes\": {\n", out);
    for (std::size_t i = 0; i < 4; ++i) {
      const AxisMetrics& a = m.axes[i];
      std::fprintf(out,
                   "        \"%s\": {\"rms_error_after_transient\": %s, "
                   "\"max_error_after_transient\": %s, \"rms_error_after_disturbance\": %s, "
                   "\"max_error_after_disturbance\": %s, \"control_tv_per_s\": %s, "
                   "\"control_rms\": %s}%s\n",
                   kAxis[i], json_num(a.rms_error_after_transient).c_str(),
                   json_num(a.max_error_after_transient).c_str(),
                   json_num(a.rms_error_after_disturbance).c_str(),
                   json_num(a.max_error_after_disturbance).c_str(),
                   json_num(a.control_tv_per_s).c_str(), json_num(a.control_rms).c_str(),
                   i + 1 < 4 ? "," : "");
    }
    std::fprintf(out, "      }\n    }%s\n", c + 1 < metrics.size() ? "," : "");
  }
  std::fputs("  ]\n}\n", out);
  return finish(f, path);
}

namespace {
/// The metrics file's position-error table: one row per controller, the after-disturbance
/// columns only for a disturbed scenario, and each controller's status.
void write_position_table(std::FILE* out, const std::vector<ControllerMetrics>& metrics,
                          bool disturbed) {
  std::fputs("Position error |e_xyz| (m):\n\n", out);
  std::fputs("| controller | RMS after transient | max after transient |", out);
  if (disturbed) {
    std::fputs(" RMS after disturbance | max after disturbance |", out);
  }
  std::fputs(" status |\n|---|---|---|", out);
  if (disturbed) {
    std::fputs("---|---|", out);
  }
  std::fputs("---|\n", out);
  for (const ControllerMetrics& m : metrics) {
    std::fprintf(out, "| %s | %s | %s |", name_of(m.kind).c_str(),
                 md_num(m.position_rms_after_transient_m).c_str(),
                 md_num(m.position_max_after_transient_m).c_str());
    if (disturbed) {
      std::fprintf(out, " %s | %s |", md_num(m.position_rms_after_disturbance_m).c_str(),
                   md_num(m.position_max_after_disturbance_m).c_str());
    }
    std::string status = "ok";
    if (m.diverged) {
      status = "diverged at t = " + md_num(m.diverged_at_s) + " s";
    } else if (m.invalid_outputs > 0) {
      status = std::to_string(m.invalid_outputs) + " invalid outputs";
    }
    std::fprintf(out, " %s |\n", status.c_str());
  }
}

/// The metrics file's per-axis table: error, control total variation and RMS force per axis.
void write_axis_table(std::FILE* out, const std::vector<ControllerMetrics>& metrics,
                      bool disturbed) {
  std::fputs(
      "\nPer axis (error in m or rad; force in N or N m; TV = control total variation per "
      "second):\n\n",
      out);
  std::fputs("| controller | axis | RMS e after transient | max e after transient |", out);
  if (disturbed) {
    std::fputs(" RMS e after disturbance | max e after disturbance |", out);
  }
  std::fputs(" TV of F per s | RMS F |\n|---|---|---|---|", out);
  if (disturbed) {
    std::fputs("---|---|", out);
  }
  std::fputs("---|---|\n", out);
  for (const ControllerMetrics& m : metrics) {
    for (std::size_t i = 0; i < 4; ++i) {
      const AxisMetrics& a = m.axes[i];
      std::fprintf(out, "| %s | %s (%s, %s) | %s | %s |", name_of(m.kind).c_str(), kAxis[i],
                   kErrUnit[i], kForceUnit[i], md_num(a.rms_error_after_transient).c_str(),
                   md_num(a.max_error_after_transient).c_str());
      if (disturbed) {
        std::fprintf(out, " %s | %s |", md_num(a.rms_error_after_disturbance).c_str(),
                     md_num(a.max_error_after_disturbance).c_str());
      }
      std::fprintf(out, " %s | %s |\n", md_num(a.control_tv_per_s).c_str(),
                   md_num(a.control_rms).c_str());
    }
  }
}

/// The metrics file's reference-feasibility table (thrust shares) and its warning, if any.
void write_feasibility_table(std::FILE* out, const FeasibilityReport& fr) {
  std::fprintf(out,
               "\nReference feasibility: thrust share |t_i| / max_i that exact tracking needs "
               "(unconstrained allocation of %s%s):\n\n",
               fr.source.c_str(), fr.disturbance_included ? ", disturbance included" : "");
  std::fputs("| thruster | max (N) | peak share | at t (s) | RMS share |\n|---|---|---|---|---|\n",
             out);
  for (const ThrusterShare& t : fr.thrusters) {
    std::fprintf(out, "| %s | %s | %s | %s | %s |\n", t.name.c_str(),
                 md_num(t.max_thrust_n).c_str(), md_num(t.peak_share).c_str(),
                 md_num(t.peak_time_s).c_str(), md_num(t.rms_share).c_str());
  }
  if (const std::string w = feasibility_warning(fr); !w.empty()) {
    std::fprintf(out, "\n**%s**\n", w.c_str());
  }
}
}  // namespace

std::string write_metrics_md(const std::string& path, const ScenarioConfig& scenario,
                             const std::vector<ControllerMetrics>& metrics,
                             const FeasibilityReport* feasibility) {
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) {
    return open_error(path);
  }
  std::FILE* out = f.get();
  const ScenarioConfig& s = scenario;
  const bool disturbed = s.disturbance.enabled;
  std::fprintf(out, "### %s\n\n", s.name.c_str());
  if (!s.description.empty()) {
    std::fprintf(out, "%s\n\n", s.description.c_str());
  }
  std::fprintf(out,
               "Ts = %s s, TDE delay h = %s s, duration %s s, RK4 inner step <= %s s, "
               "transient %s s, disturbance %s.\n\n",
               md_num(s.sim.sample_period_s).c_str(), md_num(s.controller.tde_delay_s).c_str(),
               md_num(s.sim.duration_s).c_str(), md_num(s.sim.inner_step_max_s).c_str(),
               md_num(s.sim.transient_s).c_str(),
               disturbed ? ("from t = " + md_num(s.disturbance.start_s) + " s").c_str() : "off");

  write_position_table(out, metrics, disturbed);
  write_axis_table(out, metrics, disturbed);
  if (feasibility != nullptr && feasibility->valid) {
    write_feasibility_table(out, *feasibility);
  }
  return finish(f, path);
}

std::string write_results(const std::string& dir, const ScenarioConfig& scenario,
                          const ScenarioRun& run, const std::vector<ControllerMetrics>& metrics,
                          const FeasibilityReport* feasibility) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return dir + ": cannot create directory: " + ec.message();
  }
  std::string err = write_timeseries_csv(dir + "/timeseries.csv", scenario, run);
  if (err.empty()) {
    err = write_metrics_json(dir + "/metrics.json", scenario, metrics, feasibility);
  }
  if (err.empty()) {
    err = write_metrics_md(dir + "/metrics.md", scenario, metrics, feasibility);
  }
  if (err.empty()) {
    const std::string path = dir + "/scenario.toml";
    File f(std::fopen(path.c_str(), "wb"));
    if (!f) {
      return open_error(path);
    }
    std::fputs(to_toml(scenario).c_str(), f.get());
    err = finish(f, path);
  }
  return err;
}

}  // namespace auv::sim
