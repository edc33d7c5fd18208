#include "auv/sim/sweep.hpp"

#include <toml++/toml.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "auv/config/config_schema.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/text_file.hpp"
#include "auv/hal/time.hpp"
#include "auv/protocol/text_codec.hpp"
#include "auv/sim/measurement.hpp"
#include "auv/sim/output.hpp"
#include "auv/sim/runner.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim {

namespace {

namespace fs = std::filesystem;
using proto::json_escape;

/// A TOML value as the text a --set takes.
std::string value_text(const toml::node& n) {
  if (const auto* f = n.as_floating_point(); f != nullptr) {
    return auv::config::format_toml_float(f->get());
  }
  if (const auto* i = n.as_integer(); i != nullptr) {
    return std::to_string(i->get());
  }
  if (const auto* b = n.as_boolean(); b != nullptr) {
    return b->get() ? "true" : "false";
  }
  std::ostringstream os;
  if (const toml::array* a = n.as_array(); a != nullptr) {
    os << "[";
    for (std::size_t i = 0; i < a->size(); ++i) {
      os << (i == 0 ? "" : ", ") << value_text((*a)[i]);
    }
    os << "]";
  } else if (const auto* s = n.as_string(); s != nullptr) {
    os << toml::toml_formatter(*s, toml::format_flags::none);
  } else {
    os << "?";
  }
  return os.str();
}

/// A [random.keys] range {min = ..., max = ...} at `key` into `out`: a whole number per case when
/// both are integers, else a real number; false with `err` naming `key` (and `where`) unless
/// both are finite and min <= max.
bool read_range_axis(const toml::table& range, const std::string& key, const std::string& where,
                     std::vector<SweepAxis>& out, std::string& err) {
  SweepAxis a;
  a.key = key;
  a.is_range = true;
  if (range["min"].is_integer() && range["max"].is_integer()) {
    // Both integers: a whole number per case (a seed). The span fits an unsigned 64-bit.
    a.is_integer = true;
    // is_integer() above: both values are there (value_or's 0 is never taken).
    a.int_min = range["min"].value_or(std::int64_t{0});
    a.int_max = range["max"].value_or(std::int64_t{0});
    if (a.int_min > a.int_max) {
      err = where + " key '" + key + "': a range needs min <= max";
      return false;
    }
    out.push_back(a);
    return true;
  }
  const auto lo = range["min"].value<double>();
  const auto hi = range["max"].value<double>();
  if (!lo || !hi || !std::isfinite(*lo) || !std::isfinite(*hi) || *lo > *hi) {
    err = where + " key '" + key + "': a range needs finite numbers min <= max";
    return false;
  }
  a.min = *lo;
  a.max = *hi;
  out.push_back(a);
  return true;
}

/// The list of values `v` at `key` into `out` (each as the text a --set takes); false with `err`
/// naming `key` (and `where`) when `v` is no list, an empty one or one holding a table, and for
/// sim.controllers (the top-level 'controllers' names them). `random`: a range is allowed too
/// (said in the error).
bool read_list_axis(const toml::node& v, const std::string& key, const bool random,
                    const std::string& where, std::vector<SweepAxis>& out, std::string& err) {
  const toml::array* arr = v.as_array();
  if (arr == nullptr || arr->empty()) {
    err = where + " key '" + key + "': expected a non-empty list of values" +
          (random ? " or a range {min = ..., max = ...}" : "");
    return false;
  }
  if (key == "sim.controllers") {
    err = where + " key 'sim.controllers': name the controllers with the top-level 'controllers'";
    return false;
  }
  SweepAxis a;
  a.key = key;
  for (const toml::node& e : *arr) {
    if (e.is_table()) {
      err = where + " key '" + key + "': a value may not be a table";
      return false;
    }
    a.values.push_back(value_text(e));
  }
  out.push_back(a);
  return true;
}

/// Reads the leaves of `t` (a [grid] or [random.keys] table) into axes; nested tables give
/// dotted keys ([grid.gains] delta = [...] is "gains.delta").
bool read_axes(const toml::table& t, const std::string& prefix, const bool random,
               const std::string& where, std::vector<SweepAxis>& out, std::string& err) {
  for (const auto& [k, v] : t) {
    const std::string key =
        prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    const toml::table* sub = v.as_table();
    const bool is_range =
        sub != nullptr && sub->size() == 2 && sub->contains("min") && sub->contains("max");
    bool ok = false;
    if (sub != nullptr && !(random && is_range)) {
      ok = read_axes(*sub, key, random, where, out, err);
    } else if (sub != nullptr) {
      ok = read_range_axis(*sub, key, where, out, err);
    } else {
      ok = read_list_axis(v, key, random, where, out, err);
    }
    if (!ok) {
      return false;
    }
  }
  return true;
}

/// RFC 4180 field: quoted when it holds a comma, a quote or a newline.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) {
    return s;
  }
  std::string out = "\"";
  for (const char c : s) {
    out += c;
    if (c == '"') {
      out += '"';
    }
  }
  return out + "\"";
}

/// Reads the JSON string starting at text[pos] == '"'; advances pos past it.
bool read_json_string(const std::string& text, std::size_t& pos, std::string& out) {
  if (pos >= text.size() || text[pos] != '"') {
    return false;
  }
  out.clear();
  for (++pos; pos < text.size(); ++pos) {
    const char c = text[pos];
    if (c == '"') {
      ++pos;
      return true;
    }
    if (c != '\\') {
      out += c;
      continue;
    }
    if (++pos >= text.size()) {
      return false;
    }
    const char e = text[pos];
    if (e == 'n') {
      out += '\n';
    } else if (e == 'u' && pos + 4 < text.size()) {
      out += static_cast<char>(std::strtol(text.substr(pos + 1, 4).c_str(), nullptr, 16));
      pos += 4;
    } else {
      out += e;
    }
  }
  return false;
}

/// The array of strings under "name" in a case JSON (the format case_json() writes).
bool json_string_array(const std::string& text, const std::string& name,
                       std::vector<std::string>& out) {
  const std::string tag = "\"" + name + "\": [";
  std::size_t pos = text.find(tag);
  if (pos == std::string::npos) {
    return false;
  }
  pos += tag.size();
  out.clear();
  for (;;) {
    while (pos < text.size() && std::isspace(static_cast<unsigned char>(text[pos])) != 0) {
      ++pos;
    }
    if (pos >= text.size()) {
      return false;
    }
    if (text[pos] == ']') {
      return true;
    }
    if (text[pos] == ',') {
      ++pos;
      continue;
    }
    std::string s;
    if (!read_json_string(text, pos, s)) {
      return false;
    }
    out.push_back(std::move(s));
  }
}

std::vector<std::string> axis_assignments(const SweepSpec& spec, const SweepCase& c) {
  std::vector<std::string> out;
  out.reserve(spec.axes.size() + spec.ties.size());
  for (std::size_t i = 0; i < spec.axes.size(); ++i) {
    out.push_back(spec.axes[i].key + "=" + c.values[i]);
  }
  for (const auto& [key, axis] : spec.ties) {
    out.push_back(key + "=" + c.values[axis]);
  }
  return out;
}

/// One row per controller for results.csv.
std::vector<std::string> csv_rows(const SweepCase& c, const std::vector<ControllerMetrics>& ms) {
  std::vector<std::string> rows;
  for (const ControllerMetrics& m : ms) {
    std::string row = std::to_string(c.index);
    for (const std::string& v : c.values) {
      row += "," + csv_field(v);
    }
    const double tv =
        m.axes[0].control_tv_per_s + m.axes[1].control_tv_per_s + m.axes[2].control_tv_per_s;
    row += "," + std::string(control::to_string(m.kind)) + "," + (m.diverged ? "1" : "0") + "," +
           csv_num(m.position_rms_after_transient_m) + "," +
           csv_num(m.position_rms_after_disturbance_m) + "," +
           csv_num(m.position_max_after_transient_m) + "," + csv_num(tv);
    rows.push_back(row);
  }
  return rows;
}

/// One row per law for results.csv (runner = "can").
std::vector<std::string> can_csv_rows(const SweepSpec& spec, const SweepCase& c,
                                      const std::vector<CanCaseMetrics>& ms) {
  std::vector<std::string> rows;
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const CanCaseMetrics& m = ms[i];
    std::string row = std::to_string(c.index);
    for (const std::string& v : c.values) {
      row += "," + csv_field(v);
    }
    row += "," + std::string(control::to_string(spec.controllers[i])) + "," +
           std::to_string(m.tracking_steps) + "," + csv_num(m.firmware_start_s) + "," +
           csv_num(m.position_rms_m) + "," + csv_num(m.position_rms_scripted_m) + "," +
           csv_num(m.direct_position_rms_m) + "," + csv_num(m.ratio) + "," +
           csv_num(m.position_max_m) + "," + csv_num(m.estimate_position_rms_m) + "," +
           csv_num(m.nees_in_95_share) + "," + (m.failsafe ? "1" : "0") + "," +
           csv_field(m.failsafe_cause) + "," + std::to_string(m.refusals) + "," +
           std::to_string(m.late_drops) + "," + std::to_string(m.missed_steps) + "," +
           std::to_string(m.policy_triggers) + "," + csv_num(m.policy_first_s);
    rows.push_back(row);
  }
  return rows;
}

std::string can_case_json(const SweepSpec& spec, const SweepCase& c,
                          const std::vector<CanCaseMetrics>& ms, const double wall_s) {
  std::ostringstream o;
  o << "{\n  \"sweep\": \"" << json_escape(spec.name)
    << "\",\n  \"runner\": \"can\",\n  \"case\": " << c.index << ",\n  \"scenario\": \""
    << json_escape(spec.scenario_path) << "\",\n  \"fw_config\": \""
    << json_escape(spec.fw_config_path) << "\",\n  \"node_config\": \""
    << json_escape(spec.node_config_path) << "\",\n  \"overrides\": [";
  const std::vector<std::string> a = axis_assignments(spec, c);
  for (std::size_t i = 0; i < a.size(); ++i) {
    o << (i == 0 ? "\"" : ", \"") << json_escape(a[i]) << "\"";
  }
  o << "],\n  \"controllers\": [\n";
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const CanCaseMetrics& m = ms[i];
    o << "    {\"name\": \"" << control::to_string(spec.controllers[i])
      << "\", \"tracking_steps\": " << m.tracking_steps
      << ", \"firmware_start_s\": " << json_num(m.firmware_start_s)
      << ", \"position_rms_m\": " << json_num(m.position_rms_m)
      << ", \"position_rms_scripted_m\": " << json_num(m.position_rms_scripted_m)
      << ", \"direct_position_rms_m\": " << json_num(m.direct_position_rms_m)
      << ", \"ratio\": " << json_num(m.ratio)
      << ", \"failsafe\": " << (m.failsafe ? "true" : "false") << ", \"failsafe_cause\": \""
      << json_escape(m.failsafe_cause) << "\"}" << (i + 1 < ms.size() ? "," : "") << "\n";
  }
  o << "  ],\n  \"wall_time_s\": " << json_num(wall_s) << ",\n  \"csv_rows\": [\n";
  const std::vector<std::string> rows = can_csv_rows(spec, c, ms);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    o << "    \"" << json_escape(rows[i]) << "\"" << (i + 1 < rows.size() ? "," : "") << "\n";
  }
  o << "  ]\n}\n";
  return o.str();
}

std::string case_json(const SweepSpec& spec, const SweepCase& c,
                      const std::vector<ControllerMetrics>& ms, const double wall_s) {
  std::ostringstream o;
  o << "{\n  \"sweep\": \"" << json_escape(spec.name) << "\",\n  \"case\": " << c.index
    << ",\n  \"scenario\": \"" << json_escape(spec.scenario_path) << "\",\n  \"overrides\": [";
  const std::vector<std::string> a = axis_assignments(spec, c);
  for (std::size_t i = 0; i < a.size(); ++i) {
    o << (i == 0 ? "\"" : ", \"") << json_escape(a[i]) << "\"";
  }
  o << "],\n  \"controllers\": [\n";
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const ControllerMetrics& m = ms[i];
    o << "    {\"name\": \"" << control::to_string(m.kind)
      << "\", \"diverged\": " << (m.diverged ? "true" : "false")
      << ", \"position_rms_after_transient_m\": " << json_num(m.position_rms_after_transient_m)
      << ", \"position_rms_after_disturbance_m\": " << json_num(m.position_rms_after_disturbance_m)
      << ", \"position_max_after_transient_m\": " << json_num(m.position_max_after_transient_m)
      << ", \"position_max_after_disturbance_m\": " << json_num(m.position_max_after_disturbance_m)
      << ", \"control_tv_per_s\": [" << json_num(m.axes[0].control_tv_per_s) << ", "
      << json_num(m.axes[1].control_tv_per_s) << ", " << json_num(m.axes[2].control_tv_per_s)
      << ", " << json_num(m.axes[3].control_tv_per_s) << "]}" << (i + 1 < ms.size() ? "," : "")
      << "\n";
  }
  o << "  ],\n  \"wall_time_s\": " << json_num(wall_s) << ",\n  \"csv_rows\": [\n";
  const std::vector<std::string> rows = csv_rows(c, ms);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    o << "    \"" << json_escape(rows[i]) << "\"" << (i + 1 < rows.size() ? "," : "") << "\n";
  }
  o << "  ]\n}\n";
  return o.str();
}

std::string case_path(const std::string& dir, const std::size_t index) {
  return dir + "/cases/" + std::to_string(index) + ".json";
}

/// Writes `text` to `path` through a temp file in the same folder and a rename.
std::string write_atomically(const std::string& path, const std::string& text, unsigned worker) {
  const std::string tmp =
      path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(worker);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    return tmp + ": cannot open for writing: " + std::strerror(errno);
  }
  const bool wrote = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !wrote) {
    std::remove(tmp.c_str());
    return tmp + ": write error";
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    return path + ": rename failed: " + ec.message();
  }
  return {};
}

/// Reads the complete case JSONs of DIR/cases. `rows[index]` = its CSV rows. Error when a file
/// does not match this spec (other overrides or controllers).
std::string read_done(const SweepSpec& spec, const std::string& dir,
                      std::map<std::size_t, std::vector<std::string>>& rows) {
  const std::size_t n = sweep_case_count(spec);
  std::error_code ec;
  fs::directory_iterator it(dir + "/cases", ec);
  if (ec) {
    return {};  // no folder yet: nothing done
  }
  for (const fs::directory_entry& e : it) {
    const std::string fname = e.path().filename().string();
    if (fname.size() < 6 || fname.substr(fname.size() - 5) != ".json" ||
        fname.find_first_not_of("0123456789") != fname.size() - 5) {
      continue;  // temp files of a killed run, anything else
    }
    const unsigned long long parsed = std::stoull(fname.substr(0, fname.size() - 5));
    if (parsed > std::numeric_limits<std::size_t>::max()) {
      continue;  // no case index of this build (32-bit targets)
    }
    const auto index = static_cast<std::size_t>(parsed);
    std::string text;
    std::string err;
    if (!hal::read_text_file(e.path().string(), text, err)) {
      return err;
    }
    std::vector<std::string> overrides;
    std::vector<std::string> case_rows;
    if (!json_string_array(text, "overrides", overrides) ||
        !json_string_array(text, "csv_rows", case_rows)) {
      return e.path().string() + ": not a case file of auv-sim sweep";
    }
    const bool can_file = text.find("\"runner\": \"can\"") != std::string::npos;
    if (index >= n || overrides != axis_assignments(spec, sweep_case(spec, index)) ||
        case_rows.size() != spec.controllers.size() ||
        can_file != (spec.runner == SweepRunner::kCan)) {
      return e.path().string() +
             ": written by another sweep spec (its case, overrides, controllers or runner differ "
             "from " +
             spec.path + "); use another --out or remove " + dir;
    }
    rows[index] = std::move(case_rows);
  }
  return {};
}

std::string write_csv(const SweepSpec& spec, const std::string& dir,
                      const std::map<std::size_t, std::vector<std::string>>& rows) {
  std::string text = sweep_csv_header(spec) + "\n";
  for (const auto& [index, case_rows] : rows) {
    for (const std::string& r : case_rows) {
      text += r + "\n";
    }
  }
  return write_atomically(dir + "/results.csv", text, 9999);
}

std::string format_duration(const double s) {
  char buf[32];
  if (!std::isfinite(s)) {
    return "?";
  }
  if (s < 120.0) {
    std::snprintf(buf, sizeof buf, "%.0f s", s);
  } else {
    std::snprintf(buf, sizeof buf, "%.1f min", s / 60.0);
  }
  return buf;
}

}  // namespace

namespace {

/// The spec's text as TOML, or false with the error (unreadable, not UTF-8, a syntax error).
bool parse_spec_file(const std::string& path, toml::table& root, std::string& error) {
  std::string text;
  if (!hal::read_text_file(path, text, error)) {
    error += " (sweep spec)";
    return false;
  }
  return auv::config::parse_named_document(text, path, root, error);
}

bool check_spec_keys(const toml::table& root, const std::string& where, std::string& error) {
  for (const auto& [k, v] : root) {
    static const std::set<std::string> kKnown = {
        "description", "scenario", "controllers", "set",       "grid",
        "random",      "tie",      "runner",      "fw_config", "node_config"};
    if (kKnown.count(std::string(k.str())) == 0) {
      error = where + " unknown key '" + std::string(k.str()) +
              "' (known: description, scenario, controllers, runner, fw_config, node_config, "
              "[set], [grid], [random], [tie])";
      return false;
    }
  }
  return true;
}

/// scenario, runner, and with runner = "can" fw_config and node_config (paths resolved
/// against the spec's folder).
bool read_spec_files(const toml::table& root, const std::string& path, const std::string& where,
                     SweepSpec& spec, std::string& error) {
  const auto scenario = root["scenario"].value<std::string>();
  if (!scenario) {
    error = where +
            " key 'scenario': missing or not a string (the base scenario file, relative "
            "to the spec's folder)";
    return false;
  }
  const fs::path base = fs::path(*scenario).is_absolute()
                            ? fs::path(*scenario)
                            : fs::path(path).parent_path() / *scenario;
  spec.scenario_path = base.lexically_normal().string();
  const auto resolve = [&path](const std::string& p) {
    const fs::path f = fs::path(p).is_absolute() ? fs::path(p) : fs::path(path).parent_path() / p;
    return f.lexically_normal().string();
  };
  if (const toml::node* runner = root.get("runner"); runner != nullptr) {
    const std::string r = runner->value_or(std::string());
    if (r != "direct" && r != "can") {
      error = where +
              " key 'runner': expected \"direct\" (the direct lock-step loop, the "
              "default) or \"can\" (the firmware over CAN, one process)";
      return false;
    }
    spec.runner = r == "can" ? SweepRunner::kCan : SweepRunner::kDirect;
  }
  for (const char* file_key : {"fw_config", "node_config"}) {
    const toml::node* n = root.get(file_key);
    if (spec.runner != SweepRunner::kCan) {
      if (n != nullptr) {
        error = where + " key '" + file_key + "': only with runner = \"can\"";
        return false;
      }
      continue;
    }
    if (n == nullptr || !n->is_string()) {
      error = where + " key '" + file_key + "': missing or not a string (runner = \"can\" needs " +
              (std::string(file_key) == "fw_config"
                   ? "the auv-fw config, e.g. \"../../firmware/config/auv-fw.toml\""
                   : "the node config, e.g. \"../can_node/config/sensors_default.toml\"") +
              ", relative to the spec's folder)";
      return false;
    }
    (std::string(file_key) == "fw_config" ? spec.fw_config_path : spec.node_config_path) =
        resolve(n->as_string()->get());
  }
  return true;
}

bool read_spec_controllers(const toml::table& root, const std::string& where, SweepSpec& spec,
                           std::string& error) {
  const toml::array* ctl = root["controllers"].as_array();
  if (ctl == nullptr || ctl->empty()) {
    error = where + " key 'controllers': missing or empty (a list, e.g. [\"gsta_tde\", \"tdc\"])";
    return false;
  }
  std::string joined;
  for (const toml::node& n : *ctl) {
    if (!n.is_string()) {
      error = where + " key 'controllers': expected a list of strings";
      return false;
    }
    joined += (joined.empty() ? "" : ",") + n.as_string()->get();
  }
  std::string err;
  const auto kinds = parse_controller_list(joined, err);
  if (!kinds) {
    error = where + " key 'controllers': " + err;
    return false;
  }
  spec.controllers = *kinds;
  return true;
}

/// [set]: leaves are single values applied to every case.
bool read_spec_set(const toml::table& root, const std::string& where, SweepSpec& spec,
                   std::string& error) {
  const toml::node* set = root.get("set");
  if (set == nullptr) {
    return true;
  }
  if (!set->is_table()) {
    error = where + " key 'set': expected a table of scenario keys";
    return false;
  }
  const std::function<bool(const toml::table&, const std::string&)> walk =
      [&](const toml::table& t, const std::string& prefix) {
        for (const auto& [k, v] : t) {
          const std::string key =
              prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
          if (const toml::table* sub = v.as_table(); sub != nullptr) {
            if (!walk(*sub, key)) {
              return false;
            }
          } else {
            if (key == "sim.controllers") {
              error = where + " [set] key 'sim.controllers': use the top-level 'controllers'";
              return false;
            }
            spec.fixed_overrides.push_back(key + "=" + value_text(v));
          }
        }
        return true;
      };
  return walk(*set->as_table(), "");
}

/// [random]: cases, seed and the swept keys of [random.keys].
bool read_spec_random(const toml::node* random, const std::string& where, SweepSpec& spec,
                      std::string& error) {
  const toml::table* r = random->as_table();
  if (r == nullptr) {
    error = where + " key 'random': expected a table";
    return false;
  }
  for (const auto& [k, v] : *r) {
    const std::string key(k.str());
    if (key != "cases" && key != "seed" && key != "keys") {
      error = where + " [random] unknown key '" + key + "' (known: cases, seed, keys)";
      return false;
    }
  }
  const auto cases = (*r)["cases"].value<std::int64_t>();
  if (!(*r)["cases"].is_integer() || !cases || *cases < 1 ||
      static_cast<std::uint64_t>(*cases) > kMaxSweepCases) {
    error = where + " [random] key 'cases': expected an integer in [1, " +
            std::to_string(kMaxSweepCases) + "]";
    return false;
  }
  spec.random_cases = static_cast<std::size_t>(*cases);
  const auto seed = (*r)["seed"].value<std::int64_t>();
  if (!(*r)["seed"].is_integer() || !seed || *seed < 0) {
    error = where + " [random] key 'seed': expected an integer >= 0";
    return false;
  }
  spec.seed = static_cast<std::uint64_t>(*seed);
  const toml::table* keys = (*r)["keys"].as_table();
  if (keys == nullptr || !read_axes(*keys, "", true, where + " [random.keys]", spec.axes, error)) {
    if (error.empty()) {
      error = where + " [random] needs a table [random.keys] of swept keys";
    }
    return false;
  }
  return true;
}

/// Exactly one of [grid] and [random]; at least one swept key.
bool read_spec_axes(const toml::table& root, const std::string& where, SweepSpec& spec,
                    std::string& error) {
  const toml::node* grid = root.get("grid");
  const toml::node* random = root.get("random");
  if ((grid == nullptr) == (random == nullptr)) {
    error = where +
            " needs exactly one of [grid] (per key a list of values) and [random] "
            "(cases, seed, [random.keys])";
    return false;
  }
  if (grid != nullptr) {
    spec.mode = SweepMode::kGrid;
    if (!grid->is_table() ||
        !read_axes(*grid->as_table(), "", false, where + " [grid]", spec.axes, error)) {
      if (error.empty()) {
        error = where + " key 'grid': expected a table";
      }
      return false;
    }
  } else {
    spec.mode = SweepMode::kRandom;
    if (!read_spec_random(random, where, spec, error)) {
      return false;
    }
  }
  if (spec.axes.empty()) {
    error = where + " no swept key: give at least one key in [grid] or [random.keys]";
    return false;
  }
  return true;
}

/// [tie] "key" = "swept key": `key` takes the swept key's value in every case.
bool read_spec_ties(const toml::table& root, const std::string& where, SweepSpec& spec,
                    std::string& error) {
  const toml::node* tie = root.get("tie");
  if (tie == nullptr) {
    return true;
  }
  const toml::table* t = tie->as_table();
  if (t == nullptr) {
    error = where + " key 'tie': expected a table of \"key\" = \"swept key\"";
    return false;
  }
  for (const auto& [k, v] : *t) {
    const std::string key(k.str());
    const std::optional<std::string> source = v.value<std::string>();
    std::size_t axis = spec.axes.size();
    for (std::size_t i = 0; source && i < spec.axes.size(); ++i) {
      if (spec.axes[i].key == *source) {
        axis = i;
      }
    }
    const bool swept = std::any_of(spec.axes.begin(), spec.axes.end(),
                                   [&key](const SweepAxis& a) { return a.key == key; });
    if (!v.is_string() || axis == spec.axes.size()) {
      error = where + " [tie] key '" + key +
              "': expected the name of a swept key (a string naming a key of [grid] or "
              "[random.keys])";
      return false;
    }
    if (swept || key == "sim.controllers") {
      error = where + " [tie] key '" + key +
              "': " + (swept ? "is swept itself" : "name the controllers with 'controllers'");
      return false;
    }
    spec.ties.emplace_back(key, axis);
  }
  return true;
}

/// node.* and fw.* name the CAN run's two config files; the law is the spec's `controllers`;
/// a grid expands to at most kMaxSweepCases cases.
bool check_swept_keys(const std::string& where, const SweepSpec& spec, std::string& error) {
  std::vector<std::string> all_keys;
  all_keys.reserve(spec.axes.size() + spec.ties.size() + spec.fixed_overrides.size());
  for (const SweepAxis& a : spec.axes) {
    all_keys.push_back(a.key);
  }
  for (const auto& [key, axis] : spec.ties) {
    all_keys.push_back(key);
  }
  for (const std::string& o : spec.fixed_overrides) {
    all_keys.push_back(o.substr(0, o.find('=')));
  }
  for (const std::string& key : all_keys) {
    const bool config_key = key.rfind("node.", 0) == 0 || key.rfind("fw.", 0) == 0;
    if (config_key && spec.runner != SweepRunner::kCan) {
      error = where + " key '" + key + "': node.* and fw.* keys need runner = \"can\"";
      return false;
    }
    if (key == "fw.controller.kind") {
      error = where + " key 'fw.controller.kind': name the laws with the top-level 'controllers'";
      return false;
    }
  }
  if (spec.mode == SweepMode::kGrid) {
    double product = 1.0;
    for (const SweepAxis& a : spec.axes) {
      product *= static_cast<double>(a.values.size());
    }
    if (product > static_cast<double>(kMaxSweepCases)) {
      char buf[48];
      std::snprintf(buf, sizeof buf, "%.0f", product);
      error =
          where + " [grid] expands to " + buf + " cases: at most " + std::to_string(kMaxSweepCases);
      return false;
    }
  }
  return true;
}

}  // namespace

bool load_sweep_spec(const std::string& path, SweepSpec& spec, std::string& error) {
  spec = SweepSpec{};
  spec.path = path;
  spec.name = fs::path(path).stem().string();
  toml::table root;
  if (!parse_spec_file(path, root, error)) {
    return false;
  }
  const std::string where = path + ":";
  return check_spec_keys(root, where, error) && read_spec_files(root, path, where, spec, error) &&
         read_spec_controllers(root, where, spec, error) &&
         read_spec_set(root, where, spec, error) && read_spec_axes(root, where, spec, error) &&
         read_spec_ties(root, where, spec, error) && check_swept_keys(where, spec, error);
}

std::size_t sweep_case_count(const SweepSpec& spec) {
  if (spec.mode == SweepMode::kRandom) {
    return spec.random_cases;
  }
  std::size_t n = 1;
  for (const SweepAxis& a : spec.axes) {
    n *= a.values.size();
  }
  return n;
}

SweepCase sweep_case(const SweepSpec& spec, const std::size_t index) {
  SweepCase c;
  c.index = index;
  c.values.resize(spec.axes.size());
  if (spec.mode == SweepMode::kGrid) {
    std::size_t rest = index;
    for (std::size_t i = spec.axes.size(); i-- > 0;) {
      const std::size_t n = spec.axes[i].values.size();
      c.values[i] = spec.axes[i].values[rest % n];
      rest /= n;
    }
    return c;
  }
  std::seed_seq seq{static_cast<std::uint32_t>(spec.seed & 0xFFFFFFFFU),
                    static_cast<std::uint32_t>(spec.seed >> 32U),
                    static_cast<std::uint32_t>(index & 0xFFFFFFFFU),
                    static_cast<std::uint32_t>(static_cast<std::uint64_t>(index) >> 32U)};
  std::mt19937_64 rng(seq);
  for (std::size_t i = 0; i < spec.axes.size(); ++i) {
    const SweepAxis& a = spec.axes[i];
    const std::uint64_t draw = rng();
    if (a.is_integer) {
      const std::uint64_t span =
          static_cast<std::uint64_t>(a.int_max) - static_cast<std::uint64_t>(a.int_min);
      const std::uint64_t offset = span == UINT64_MAX ? draw : draw % (span + 1U);
      c.values[i] =
          std::to_string(static_cast<std::int64_t>(static_cast<std::uint64_t>(a.int_min) + offset));
    } else if (a.is_range) {
      const double u = static_cast<double>(draw >> 11U) * 0x1.0p-53;
      c.values[i] = auv::config::format_toml_float(a.min + (a.max - a.min) * u);
    } else {
      c.values[i] = a.values[static_cast<std::size_t>(draw % a.values.size())];
    }
  }
  return c;
}

std::vector<std::string> sweep_case_overrides(const SweepSpec& spec, const SweepCase& c) {
  std::vector<std::string> out = spec.fixed_overrides;
  const std::vector<std::string> a = axis_assignments(spec, c);
  out.insert(out.end(), a.begin(), a.end());
  if (spec.runner == SweepRunner::kCan) {
    return out;  // the law goes to the firmware config (can_case_input)
  }
  std::string list = "[";
  for (std::size_t i = 0; i < spec.controllers.size(); ++i) {
    list += (i == 0 ? "\"" : ", \"") + std::string(control::to_string(spec.controllers[i])) + "\"";
  }
  out.push_back("sim.controllers=" + list + "]");
  return out;
}

CanCaseInput can_case_input(const SweepSpec& spec, const SweepCase& c,
                            const control::ControllerKind law) {
  CanCaseInput in;
  in.scenario_path = spec.scenario_path;
  in.fw_config_path = spec.fw_config_path;
  in.node_config_path = spec.node_config_path;
  in.overrides = sweep_case_overrides(spec, c);
  in.overrides.push_back("fw.controller.kind=" + std::string(control::to_string(law)));
  return in;
}

namespace {

/// The first error `check` finds among the cases (only --case's when `only` is set), as
/// "case K (key=value, ...): error"; empty when `check` passes every one.
std::string first_case_error(const SweepSpec& spec, const std::optional<std::size_t> only,
                             const std::function<std::string(const SweepCase&)>& check) {
  const std::size_t first = only ? *only : 0;
  const std::size_t last = only ? *only + 1 : sweep_case_count(spec);
  for (std::size_t k = first; k < last; ++k) {
    const SweepCase c = sweep_case(spec, k);
    if (const std::string e = check(c); !e.empty()) {
      std::string a;
      for (const std::string& s : axis_assignments(spec, c)) {
        a += (a.empty() ? "" : ", ") + s;
      }
      return "case " + std::to_string(k) + " (" + a + "): " + e;
    }
  }
  return {};
}

}  // namespace

std::string validate_sweep_cases(const SweepSpec& spec, const std::optional<std::size_t> only,
                                 const CanCaseRunner* can) {
  if (spec.runner == SweepRunner::kCan) {
    if (can == nullptr) {
      return spec.path +
             ": runner = \"can\": this auv-sim has no CAN runner (built without "
             "sim_host/can_node)";
    }
    // Each law's input differs only in fw.controller.kind, which the firmware schema checks:
    // the first law stands for all.
    return first_case_error(spec, only, [&](const SweepCase& c) {
      return can->validate(can_case_input(spec, c, spec.controllers.front()));
    });
  }
  std::string text;
  std::string err;
  if (!hal::read_text_file(spec.scenario_path, text, err)) {
    return spec.path + ": key 'scenario': " + err + " (scenario file)";
  }
  return first_case_error(spec, only, [&](const SweepCase& c) {
    const ScenarioLoad load =
        load_scenario_text(text, spec.scenario_path, sweep_case_overrides(spec, c));
    return load.config ? std::string() : load.error;
  });
}

std::string sweep_csv_header(const SweepSpec& spec) {
  std::string h = "case";
  for (const SweepAxis& a : spec.axes) {
    h += "," + csv_field(a.key);
  }
  if (spec.runner == SweepRunner::kCan) {
    return h +
           ",controller,tracking_steps,firmware_start_s,position_rms_m,position_rms_scripted_m,"
           "direct_position_rms_m,ratio,position_max_m,estimate_position_rms_m,"
           "estimate_nees_in_95_share,failsafe,failsafe_cause,refusals,late_drops,missed_steps,"
           "policy_triggers,policy_first_s";
  }
  return h +
         ",controller,diverged,position_rms_after_transient_m,position_rms_after_disturbance_m,"
         "position_max_after_transient_m,force_tv_xyz_n_per_s";
}

namespace {

/// The cases still to run (every case not in `done`, or only --case), and the resumed count.
std::vector<std::size_t> pending_cases(std::size_t n, const SweepOptions& opt,
                                       const std::map<std::size_t, std::vector<std::string>>& done,
                                       SweepSummary& summary) {
  std::vector<std::size_t> pending;
  if (opt.only_case) {
    if (done.count(*opt.only_case) == 0) {
      pending.push_back(*opt.only_case);
    }
    summary.skipped = pending.empty() ? 1 : 0;
  } else {
    for (std::size_t k = 0; k < n; ++k) {
      if (done.count(k) == 0) {
        pending.push_back(k);
      }
    }
    summary.skipped = done.size();
  }
  return pending;
}

/// Runs case `c` (every law), writes its JSON into place and returns its results.csv rows in
/// `rows`; an error names the case. `worker` names the temporary file.
std::string run_case(const SweepSpec& spec, const SweepOptions& opt, const std::string& base_text,
                     const SweepCase& c, unsigned worker, std::vector<std::string>& rows) {
  const std::int64_t c0_ns = hal::monotonic_ns();
  const auto wall_s = [c0_ns]() { return hal::ns_to_s(hal::monotonic_ns() - c0_ns); };
  std::string e;
  if (spec.runner == SweepRunner::kCan) {
    std::vector<CanCaseMetrics> can_metrics(spec.controllers.size());
    for (std::size_t i = 0; i < spec.controllers.size() && e.empty(); ++i) {
      e = opt.can->run(can_case_input(spec, c, spec.controllers[i]), can_metrics[i]);
      if (!e.empty()) {
        e = "case " + std::to_string(c.index) + " (" +
            std::string(control::to_string(spec.controllers[i])) + "): " + e;
      }
    }
    if (e.empty()) {
      const double wall = wall_s();
      rows = can_csv_rows(spec, c, can_metrics);
      e = write_atomically(case_path(opt.out_dir, c.index),
                           can_case_json(spec, c, can_metrics, wall), worker);
    }
    return e;
  }
  const ScenarioLoad load =
      load_scenario_text(base_text, spec.scenario_path, sweep_case_overrides(spec, c));
  if (!load.config) {
    return "case " + std::to_string(c.index) + ": " + load.error;
  }
  const std::unique_ptr<MeasurementModel> measurement = make_measurement(load.config->measurement);
  const ScenarioRun run = run_scenario(*load.config, *measurement);
  const std::vector<ControllerMetrics> metrics = compute_metrics(*load.config, run);
  const double wall = wall_s();
  const std::string json = case_json(spec, c, metrics, wall);
  e = write_atomically(case_path(opt.out_dir, c.index), json, worker);
  rows = csv_rows(c, metrics);
  return e;
}

/// results.csv rebuilt from the complete case files (no duplicate, no lost row) and opened for
/// the rows of the cases still to run; null with --case (the table is not touched).
std::string open_results_csv(const SweepSpec& spec, const SweepOptions& opt,
                             const std::map<std::size_t, std::vector<std::string>>& done,
                             std::FILE*& csv) {
  csv = nullptr;
  if (opt.only_case) {
    return {};
  }
  if (std::string e = write_csv(spec, opt.out_dir, done); !e.empty()) {
    return e;
  }
  const std::string csv_path = opt.out_dir + "/results.csv";
  csv = std::fopen(csv_path.c_str(), "ab");
  if (csv == nullptr) {
    return csv_path + ": cannot open for appending: " + std::strerror(errno);
  }
  return {};
}

/// The cases of one run_sweep on `opt.jobs` threads: each finished case's rows go to the open
/// results.csv (if any) and into `done`; the first error stops the others.
class CasePool {
 public:
  CasePool(const SweepSpec& spec, const SweepOptions& opt, const std::string& base_text,
           const std::vector<std::size_t>& pending,
           std::map<std::size_t, std::vector<std::string>>& done, std::FILE* csv)
      : spec_(spec), opt_(opt), base_text_(base_text), pending_(pending), done_(done), csv_(csv) {}

  /// Runs every pending case and returns when all are done or one failed; progress lines on
  /// stderr (opt.progress) count from t0_ns.
  void run(const SweepSummary& summary, std::int64_t t0_ns) {
    const unsigned jobs =
        std::max(1U, std::min<unsigned>(opt_.jobs, static_cast<unsigned>(pending_.size())));
    std::vector<std::thread> threads;
    for (unsigned i = 0; i < jobs && !pending_.empty(); ++i) {
      threads.emplace_back([this, i]() { work(i); });
    }
    wait_with_progress(summary, t0_ns);
    for (std::thread& t : threads) {
      t.join();
    }
  }
  std::size_t finished() const { return finished_; }
  const std::string& first_error() const { return first_error_; }

 private:
  void work(unsigned id) {
    for (;;) {
      const std::size_t slot = next_.fetch_add(1);
      if (slot >= pending_.size() || stop_.load()) {
        return;
      }
      const SweepCase c = sweep_case(spec_, pending_[slot]);
      std::string e;
      std::vector<std::string> rows;
      try {
        e = run_case(spec_, opt_, base_text_, c, id, rows);
      } catch (const std::exception& ex) {
        e = "case " + std::to_string(c.index) + ": " + ex.what();
      }
      record(c.index, e, rows);
    }
  }

  void record(std::size_t index, const std::string& e, const std::vector<std::string>& rows) {
    const std::lock_guard<std::mutex> lock(mu_);
    if (!e.empty()) {
      if (first_error_.empty()) {
        first_error_ = e;
      }
      stop_.store(true);
    } else {
      if (csv_ != nullptr) {
        for (const std::string& r : rows) {
          std::fputs(r.c_str(), csv_);
          std::fputc('\n', csv_);
        }
        std::fflush(csv_);
      }
      done_[index] = rows;
      ++finished_;
    }
    cv_.notify_one();
  }

  void wait_with_progress(const SweepSummary& summary, std::int64_t t0_ns) {
    std::unique_lock<std::mutex> lock(mu_);
    const std::size_t n = opt_.only_case ? std::size_t{1} : summary.total;
    const auto print = [&]() {
      const double el = hal::ns_to_s(hal::monotonic_ns() - t0_ns);
      const double rate = el > 0.0 ? static_cast<double>(finished_) / el : 0.0;
      const double eta = rate > 0.0 ? static_cast<double>(pending_.size() - finished_) / rate
                                    : std::numeric_limits<double>::infinity();
      std::fprintf(
          stderr, "auv-sim sweep: %zu/%zu cases done (%zu resumed), %.1f cases/s, ETA %s\n",
          summary.skipped + finished_, n, summary.skipped, rate, format_duration(eta).c_str());
    };
    std::int64_t last_print_ns = hal::monotonic_ns();
    while (finished_ < pending_.size() && !stop_.load()) {
      cv_.wait_for(lock, std::chrono::milliseconds(500));
      const std::int64_t now_ns = hal::monotonic_ns();
      if (opt_.progress && now_ns - last_print_ns >= hal::kNsPerS) {
        print();
        last_print_ns = now_ns;
      }
    }
    if (opt_.progress && !pending_.empty() && !opt_.only_case) {
      print();
    }
  }

  const SweepSpec& spec_;
  const SweepOptions& opt_;
  const std::string& base_text_;
  const std::vector<std::size_t>& pending_;
  std::map<std::size_t, std::vector<std::string>>& done_;
  std::FILE* csv_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::atomic<std::size_t> next_{0};
  std::atomic<bool> stop_{false};
  std::size_t finished_ = 0;
  std::string first_error_;
};

}  // namespace

std::string run_sweep(const SweepSpec& spec, const SweepOptions& opt, SweepSummary& summary) {
  const std::int64_t t0_ns = hal::monotonic_ns();
  summary = SweepSummary{};
  const std::size_t n = sweep_case_count(spec);
  summary.total = n;
  if (spec.runner == SweepRunner::kCan && opt.can == nullptr) {
    return spec.path + ": runner = \"can\" needs the CAN runner (SweepOptions::can)";
  }
  std::error_code ec;
  fs::create_directories(opt.out_dir + "/cases", ec);
  if (ec) {
    return opt.out_dir + "/cases: cannot create directory: " + ec.message();
  }
  std::string base_text;
  std::string err;
  if (!hal::read_text_file(spec.scenario_path, base_text, err)) {
    return err;
  }
  std::map<std::size_t, std::vector<std::string>> done;
  if (std::string e = read_done(spec, opt.out_dir, done); !e.empty()) {
    return e;
  }
  const std::vector<std::size_t> pending = pending_cases(n, opt, done, summary);

  // Rows are appended as cases finish. A case's JSON is renamed into place before its rows are
  // appended, so a kill in between loses nothing: the next start rebuilds from the JSON.
  std::FILE* csv_raw = nullptr;
  std::string open_error = open_results_csv(spec, opt, done, csv_raw);
  // Closed on every path; the normal path closes it below to see a write error.
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> csv(csv_raw, &std::fclose);
  if (!open_error.empty()) {
    return open_error;
  }

  CasePool pool(spec, opt, base_text, pending, done, csv.get());
  pool.run(summary, t0_ns);
  summary.ran = pool.finished();
  std::string first_error = pool.first_error();
  if (csv != nullptr && std::fclose(csv.release()) != 0 && first_error.empty()) {
    first_error = opt.out_dir + "/results.csv: write error";
  }
  // Every case complete: rewrite the table in case order, so it is the same bytes however the
  // cases were run (threads, --case jobs on many machines, resumed).
  if (first_error.empty() && !opt.only_case) {
    first_error = write_csv(spec, opt.out_dir, done);
  }
  summary.wall_s = hal::ns_to_s(hal::monotonic_ns() - t0_ns);
  return first_error;
}

}  // namespace auv::sim
