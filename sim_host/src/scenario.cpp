#include "auv/sim/scenario.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>
#include <sstream>

#include "auv/hal/text_file.hpp"

namespace auv::sim {

namespace {

using control::ControllerKind;
using control::Vec4;

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Allowed interval of a number; `allow_inf` admits +inf (used for "no limit" values).
struct Range {
  double min = -kInf;
  double max = kInf;
  bool min_exclusive = false;
  bool allow_inf = false;
};

// Bounds of the keys (docs/simulator.md, next to each key): what the code can represent and a
// hovering AUV can do, with a wide margin; the same as auv-fw's for the keys both files have.
constexpr double kMaxMassKg = 1.0e6;
constexpr double kMaxDamping = 1.0e6;
constexpr double kMaxForceN = 1.0e5;
constexpr double kMaxGain = 1.0e6;
constexpr double kMaxPidGain = 1.0e7;
constexpr double kMaxDepthM = 11000.0;
constexpr double kMaxMissionS = 86400.0;
constexpr double kTwoPi = 6.283185307179586;
constexpr Range kMass{0.0, kMaxMassKg, true, false};
constexpr Range kDamping{0.0, kMaxDamping, false, false};
constexpr Range kForce{-kMaxForceN, kMaxForceN, false, false};
constexpr Range kGain{0.0, kMaxGain, true, false};
constexpr Range kGainOrZero{0.0, kMaxGain, false, false};
constexpr Range kPidGain{0.0, kMaxPidGain, false, false};
constexpr Range kAngle{-kTwoPi, kTwoPi, false, false};
constexpr Range kMissionTime{0.0, kMaxMissionS, false, false};

std::string describe(const Range& r) {
  std::ostringstream os;
  if (r.min == -kInf && r.max == kInf) {
    os << "a finite number";
  } else if (r.max == kInf) {
    os << (r.min_exclusive ? "> " : ">= ") << r.min;
  } else {
    os << "in " << (r.min_exclusive ? "(" : "[") << r.min << ", " << r.max << "]";
  }
  // (a finite upper bound with inf allowed reads "in [0, 1e+05] or inf")
  if (r.allow_inf) {
    os << " or inf";
  }
  return os.str();
}

bool in_range(const double v, const Range& r) {
  if (std::isnan(v)) {
    return false;
  }
  if (std::isinf(v)) {
    return r.allow_inf && v > 0.0;
  }
  if (r.min_exclusive ? !(v > r.min) : !(v >= r.min)) {
    return false;
  }
  return v <= r.max;
}

/// Schema-driven reader over a parsed TOML table. Every key read is recorded; anything left in
/// the table afterwards is an unknown key. The first error wins and names source and key.
class Reader {
 public:
  Reader(const toml::table& root, std::string source, std::set<std::string> override_keys)
      : root_(root), source_(std::move(source)), override_keys_(std::move(override_keys)) {}

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  void fail(const std::string& key, const std::string& msg) {
    if (error_.empty()) {
      error_ = key.empty() ? source_ + ": " + msg
                           : source_ + ": key '" + key + "'" +
                                 (from_override(key) ? " (from --set)" : "") + ": " + msg;
    }
  }

  void table(const std::string& path) { known_tables_.insert(path); }

  /// Whether the file or a --set gave `key`.
  bool has(const std::string& key) const { return root_.at_path(key).node() != nullptr; }

  bool from_override(const std::string& key) const {
    for (const std::string& o : override_keys_) {
      if (o == key || o.rfind(key + ".", 0) == 0) {
        return true;
      }
    }
    return false;
  }

  void number(const std::string& key, double& out, const Range& range) {
    const toml::node* n = lookup(key);
    if (n == nullptr) {
      return;
    }
    double v = 0.0;
    if (!as_double(*n, v)) {
      fail(key, std::string("expected a number, got ") + type_name(*n));
      return;
    }
    if (!in_range(v, range)) {
      fail(key, "value " + format(v) + " out of range: must be " + describe(range));
      return;
    }
    out = v;
  }

  void vec4(const std::string& key, Vec4& out, const Range& range) {
    const toml::node* n = lookup(key);
    if (n == nullptr) {
      return;
    }
    Vec4 v;
    double scalar = 0.0;
    if (as_double(*n, scalar)) {
      v = Vec4::Constant(scalar);
    } else if (const toml::array* a = n->as_array(); a != nullptr && a->size() == 4) {
      for (std::size_t i = 0; i < 4; ++i) {
        double c = 0.0;
        if (!as_double((*a)[i], c)) {
          fail(key,
               "element " + std::to_string(i) + ": expected a number, got " + type_name((*a)[i]));
          return;
        }
        v[static_cast<Eigen::Index>(i)] = c;
      }
    } else {
      fail(key, std::string("expected an array of 4 numbers [x, y, z, yaw] or one number, got ") +
                    (n->is_array() ? "an array of " + std::to_string(n->as_array()->size())
                                   : std::string(type_name(*n))));
      return;
    }
    for (Eigen::Index i = 0; i < 4; ++i) {
      if (!in_range(v[i], range)) {
        fail(key, "element " + std::to_string(i) + " = " + format(v[i]) +
                      " out of range: must be " + describe(range));
        return;
      }
    }
    out = v;
  }

  void boolean(const std::string& key, bool& out) {
    const toml::node* n = lookup(key);
    if (n == nullptr) {
      return;
    }
    if (!n->is_boolean()) {
      fail(key, std::string("expected true or false, got ") + type_name(*n));
      return;
    }
    out = n->as_boolean()->get();
  }

  void string(const std::string& key, std::string& out) {
    const toml::node* n = lookup(key);
    if (n == nullptr) {
      return;
    }
    if (!n->is_string()) {
      fail(key, std::string("expected a string, got ") + type_name(*n));
      return;
    }
    out = n->as_string()->get();
  }

  /// Returns false when the key is absent (out untouched) or malformed (error set).
  bool string_list(const std::string& key, std::vector<std::string>& out) {
    const toml::node* n = lookup(key);
    if (n == nullptr) {
      return false;
    }
    const toml::array* a = n->as_array();
    if (a == nullptr) {
      fail(key, std::string("expected an array of strings, got ") + type_name(*n));
      return false;
    }
    std::vector<std::string> v;
    for (const toml::node& e : *a) {
      if (!e.is_string()) {
        fail(key, std::string("expected an array of strings, found ") + type_name(e));
        return false;
      }
      v.push_back(e.as_string()->get());
    }
    out = std::move(v);
    return true;
  }

  /// Reports the first key present in the file (or --set) that no reader asked for.
  void check_unknown() { walk(root_, ""); }

  static std::string format(const double v) {
    std::ostringstream os;
    os.precision(17);
    os << v;
    return os.str();
  }

 private:
  const toml::node* lookup(const std::string& key) {
    read_.insert(key);
    const toml::node* n = root_.at_path(key).node();
    return n;
  }

  static bool as_double(const toml::node& n, double& out) {
    if (!n.is_floating_point() && !n.is_integer()) {
      return false;
    }
    const std::optional<double> v = n.value<double>();
    if (!v) {
      return false;
    }
    out = *v;
    return true;
  }

  static const char* type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::table:
        return "a table";
      case toml::node_type::array:
        return "an array";
      case toml::node_type::string:
        return "a string";
      case toml::node_type::integer:
        return "an integer";
      case toml::node_type::floating_point:
        return "a float";
      case toml::node_type::boolean:
        return "a boolean";
      case toml::node_type::date:
        return "a date";
      case toml::node_type::time:
        return "a time";
      case toml::node_type::date_time:
        return "a date-time";
      case toml::node_type::none:
        return "nothing";
    }
    return "an unknown type";
  }

  void walk(const toml::table& t, const std::string& prefix) {
    for (const auto& [k, v] : t) {
      const std::string path =
          prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      const bool known_table = known_tables_.count(path) != 0;
      if (const toml::table* sub = v.as_table(); sub != nullptr && known_table) {
        walk(*sub, path);
      } else if (known_table) {
        fail(path, "expected a table [" + path + "], got a value");
        return;
      } else if (read_.count(path) == 0) {
        fail(path, "unknown key (see docs/simulator.md for the scenario keys)");
        return;
      }
    }
  }

  const toml::table& root_;
  std::string source_;
  std::set<std::string> override_keys_;
  std::set<std::string> read_;
  std::set<std::string> known_tables_;
  std::string error_;
};

/// Applies one "--set key=value" to the table. Returns an empty string or the error.
std::string apply_override(toml::table& root, const std::string& assignment, std::string& key_out) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    return "--set '" + assignment + "': expected key=value, e.g. gains.mu1=1.5";
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value_text = assignment.substr(eq + 1);
  key_out = key;

  toml::table value_holder;
  try {
    value_holder = toml::parse("v = " + value_text);
  } catch (const toml::parse_error&) {
    // Not a TOML value: a bare word is a string (e.g. trajectory.kind=spiral).
    value_holder = toml::table{};
    value_holder.insert("v", value_text);
  }
  toml::node* value = value_holder.get("v");
  if (value == nullptr || value_text.empty()) {
    return "--set '" + assignment + "': empty value";
  }

  toml::table* t = &root;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = key.find('.', start);
    const std::string part =
        key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) {
      return "--set '" + assignment + "': empty component in key '" + key + "'";
    }
    if (dot == std::string::npos) {
      t->insert_or_assign(part, std::move(*value));
      return {};
    }
    toml::node* next = t->get(part);
    if (next == nullptr) {
      t->insert(part, toml::table{});
      next = t->get(part);
    }
    if (!next->is_table()) {
      return "--set '" + assignment + "': '" + key.substr(0, dot) + "' is not a table";
    }
    t = next->as_table();
    start = dot + 1;
  }
}

bool parse_heading_mode(const std::string& s, control::HeadingMode& out) {
  if (s == "constant") {
    out = control::HeadingMode::kConstant;
    return true;
  }
  if (s == "tangent") {
    out = control::HeadingMode::kTangent;
    return true;
  }
  return false;
}

std::string stem_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  const std::size_t dot = base.find_last_of('.');
  if (dot != std::string::npos && dot != 0) {
    base = base.substr(0, dot);
  }
  return base;
}

// [model_error] (issue 10): the simulated vehicle against the controllers' model. Kept in its own
// block: the factors are read here and applied once in read_all().
constexpr Range kMassFactor{0.0, 10.0, true, false};
constexpr Range kDampingFactor{0.0, 10.0, false, false};
constexpr Range kBuoyancyFactor{-10.0, 10.0, false, false};

void read_model_error(Reader& r, ModelError& e) {
  r.table("model_error");
  r.number("model_error.mass", e.mass, kMassFactor);
  r.number("model_error.damping", e.damping, kDampingFactor);
  r.number("model_error.m_u", e.m_u, kMassFactor);
  r.number("model_error.m_v", e.m_v, kMassFactor);
  r.number("model_error.m_w", e.m_w, kMassFactor);
  r.number("model_error.i_r", e.i_r, kMassFactor);
  r.number("model_error.k_u", e.k_u, kDampingFactor);
  r.number("model_error.k_uu", e.k_uu, kDampingFactor);
  r.number("model_error.k_v", e.k_v, kDampingFactor);
  r.number("model_error.k_vv", e.k_vv, kDampingFactor);
  r.number("model_error.k_w", e.k_w, kDampingFactor);
  r.number("model_error.k_ww", e.k_ww, kDampingFactor);
  r.number("model_error.k_r", e.k_r, kDampingFactor);
  r.number("model_error.k_rr", e.k_rr, kDampingFactor);
  r.number("model_error.buoyancy_w", e.buoyancy_w, kBuoyancyFactor);
  if (r.ok() && e.mass * std::max({e.m_u, e.m_v, e.m_w, e.i_r}) > 10.0) {
    r.fail("model_error.mass", "mass times a per-mass factor exceeds 10");
  } else if (r.ok() &&
             e.damping * std::max({e.k_u, e.k_uu, e.k_v, e.k_vv, e.k_w, e.k_ww, e.k_r, e.k_rr}) >
                 10.0) {
    r.fail("model_error.damping", "damping times a per-coefficient factor exceeds 10");
  }
}

// [measurement] (issue 10 item 4): the direct loop's sensor noise. Kept in its own block.
constexpr Range kPositionStd{0.0, 100.0, false, false};
constexpr Range kVelocityStd{0.0, 10.0, false, false};
constexpr Range kAngleStd{0.0, 3.141592653589793, false, false};

void read_measurement(Reader& r, MeasurementConfig& m) {
  r.table("measurement");
  r.boolean("measurement.noise", m.noise);
  // An integer; read as a number (exact up to kMaxNoiseSeed), then checked to be whole.
  double seed = static_cast<double>(m.noise_seed);
  r.number("measurement.noise_seed", seed,
           Range{0.0, static_cast<double>(kMaxNoiseSeed), false, false});
  if (r.ok() && seed != std::floor(seed)) {
    r.fail("measurement.noise_seed", "value " + Reader::format(seed) + " is not a whole number");
  }
  if (r.ok()) {
    m.noise_seed = static_cast<std::uint64_t>(seed);
  }
  r.number("measurement.position_std_m", m.position_std_m, kPositionStd);
  r.number("measurement.depth_std_m", m.depth_std_m, kPositionStd);
  r.number("measurement.heading_std_rad", m.heading_std_rad, kAngleStd);
  r.number("measurement.velocity_std_m_s", m.velocity_std_m_s, kVelocityStd);
  r.number("measurement.yaw_rate_std_rad_s", m.yaw_rate_std_rad_s, kVelocityStd);
}

void read_all(Reader& r, ScenarioConfig& c) {
  r.string("description", c.description);

  r.table("sim");
  r.number("sim.duration_s", c.sim.duration_s, Range{0.0, kMaxDurationS, true, false});
  r.number("sim.sample_period_s", c.sim.sample_period_s,
           Range{kMinSamplePeriodS, kMaxSamplePeriodS, false, false});
  r.number("sim.inner_step_max_s", c.sim.inner_step_max_s, Range{0.0, 1e-3, true, false});
  r.number("sim.transient_s", c.sim.transient_s, Range{0.0, kMaxDurationS, false, false});
  std::vector<std::string> names;
  if (r.string_list("sim.controllers", names)) {
    std::string joined;
    for (const std::string& n : names) {
      joined += (joined.empty() ? "" : ",") + n;
    }
    std::string err;
    if (names.empty()) {
      r.fail("sim.controllers", "empty list: name at least one controller");
    } else if (auto kinds = parse_controller_list(joined, err); kinds) {
      c.sim.controllers = *kinds;
    } else {
      r.fail("sim.controllers", err);
    }
  }

  r.table("plant");
  control::VehicleParams& p = c.model;
  r.number("plant.m_u_kg", p.m_u_kg, kMass);
  r.number("plant.m_v_kg", p.m_v_kg, kMass);
  r.number("plant.m_w_kg", p.m_w_kg, kMass);
  r.number("plant.i_r_kgm2", p.i_r_kgm2, kMass);
  r.number("plant.k_u", p.k_u, kDamping);
  r.number("plant.k_uu", p.k_uu, kDamping);
  r.number("plant.k_v", p.k_v, kDamping);
  r.number("plant.k_vv", p.k_vv, kDamping);
  r.number("plant.k_w", p.k_w, kDamping);
  r.number("plant.k_ww", p.k_ww, kDamping);
  r.number("plant.k_r", p.k_r, kDamping);
  r.number("plant.k_rr", p.k_rr, kDamping);
  r.number("plant.buoyancy_w_n", p.buoyancy_w_n, kForce);
  r.vec4("plant.initial_pose", c.initial.pose, Range{-kMaxDepthM, kMaxDepthM, false, false});
  r.vec4("plant.initial_body_vel", c.initial.body_vel, Range{-10.0, 10.0, false, false});

  read_model_error(r, c.model_error);
  c.plant = apply_model_error(c.model, c.model_error);
  read_measurement(r, c.measurement);

  r.table("disturbance");
  DisturbanceConfig& d = c.disturbance;
  r.boolean("disturbance.enabled", d.enabled);
  r.number("disturbance.start_s", d.start_s, kMissionTime);
  r.number("disturbance.surge_n", d.surge_n, kForce);
  r.number("disturbance.sway_amplitude_n", d.sway_amplitude_n, kForce);
  r.number("disturbance.heave_n", d.heave_n, kForce);
  r.number("disturbance.yaw_amplitude_nm", d.yaw_amplitude_nm, kForce);
  r.number("disturbance.frequency_hz", d.frequency_hz, Range{0.0, 10.0, false, false});

  r.table("trajectory");
  r.table("trajectory.spiral");
  r.table("trajectory.depth_yaw");
  std::string kind;
  r.string("trajectory.kind", kind);
  if (kind == "spiral") {
    c.trajectory.kind = control::TrajectoryKind::kSpiral;
  } else if (kind == "depth_yaw") {
    c.trajectory.kind = control::TrajectoryKind::kDepthYaw;
  } else if (!kind.empty()) {
    r.fail("trajectory.kind", "'" + kind + "' is not one of: spiral, depth_yaw");
  }
  control::SpiralParams& s = c.trajectory.spiral;
  r.number("trajectory.spiral.radius_m", s.radius_m, Range{0.0, 1000.0, false, false});
  r.number("trajectory.spiral.omega_rad_s", s.omega_rad_s, Range{-10.0, 10.0, false, false});
  r.number("trajectory.spiral.descent_m_s", s.descent_m_s, Range{-10.0, 10.0, false, false});
  std::string heading;
  r.string("trajectory.spiral.heading_mode", heading);
  if (!heading.empty() && !parse_heading_mode(heading, s.heading_mode)) {
    r.fail("trajectory.spiral.heading_mode", "'" + heading + "' is not one of: constant, tangent");
  }
  r.number("trajectory.spiral.heading_rad", s.heading_rad, kAngle);
  control::DepthYawParams& dy = c.trajectory.depth_yaw;
  constexpr Range kDepth{-kMaxDepthM, kMaxDepthM, false, false};
  r.number("trajectory.depth_yaw.depth_start_m", dy.depth_start_m, kDepth);
  r.number("trajectory.depth_yaw.depth_end_m", dy.depth_end_m, kDepth);
  r.number("trajectory.depth_yaw.ramp_start_s", dy.ramp_start_s, kMissionTime);
  r.number("trajectory.depth_yaw.ramp_end_s", dy.ramp_end_s, kMissionTime);
  r.number("trajectory.depth_yaw.yaw_amplitude_rad", dy.yaw_amplitude_rad, kAngle);
  r.number("trajectory.depth_yaw.yaw_frequency_hz", dy.yaw_frequency_hz,
           Range{0.0, 10.0, false, false});

  r.table("gains");
  r.table("gains.pid");
  control::ControllerConfig& g = c.controller;
  r.vec4("gains.gamma", g.gamma, kGain);
  r.vec4("gains.k1", g.gsta.k1, kGain);
  r.vec4("gains.k2", g.gsta.k2, kGain);
  r.vec4("gains.mu1", g.gsta.mu1, kGainOrZero);
  r.vec4("gains.mu2", g.gsta.mu2, kGainOrZero);
  r.vec4("gains.mbar", g.mbar, kMass);
  r.vec4("gains.delta", g.delta, Range{0.0, 1.0, false, false});
  r.number("gains.tde_delay_s", g.tde_delay_s, Range{0.0, 10.0, true, false});
  r.vec4("gains.mhat", g.mhat, Range{0.0, kMaxMassKg, false, false});
  r.vec4("gains.force_limit", g.force_limit, Range{0.0, kMaxForceN, false, true});
  r.number("gains.windup_tolerance_n", g.windup_tolerance_n, Range{0.0, kMaxForceN, false, false});
  r.vec4("gains.pid.kp", g.pid.kp, kPidGain);
  r.vec4("gains.pid.ki", g.pid.ki, kPidGain);
  r.vec4("gains.pid.kd", g.pid.kd, kPidGain);
  r.vec4("gains.pid.integral_limit", g.pid.integral_limit, Range{0.0, 1.0e6, true, true});
  r.table("gains.tdc");
  r.vec4("gains.tdc.kp", g.tdc.kp, kGain);
  r.vec4("gains.tdc.kd", g.tdc.kd, kGain);
}

constexpr const char* kRequiredKeys[] = {"sim.duration_s", "sim.sample_period_s",
                                         "trajectory.kind"};

std::string format_samples(double n) {
  std::ostringstream os;
  os.precision(6);
  os << n;
  return os.str();
}

/// The scenario keys that feed the fields a ConfigError is about.
const char* keys_for(const control::ConfigError err) {
  switch (err) {
    case control::ConfigError::kBadPeriod:
      return "sim.sample_period_s";
    case control::ConfigError::kBadDelay:
      return "gains.tde_delay_s against sim.sample_period_s";
    case control::ConfigError::kBadGain:
      return "gains.gamma, k1, k2, mu1, mu2, delta, windup_tolerance_n, gains.pid.* and "
             "gains.tdc.*";
    case control::ConfigError::kBadMass:
      return "gains.mbar, gains.mhat and the plant masses";
    case control::ConfigError::kBadLimit:
      return "gains.force_limit";
    case control::ConfigError::kBadModel:
      return "[plant]";
    default:
      return "[gains] and [plant]";
  }
}

void check_consistency(Reader& r, const ScenarioConfig& c) {
  if (!r.ok()) {
    return;
  }
  // What defines the experiment has no default: an empty or truncated file is refused.
  for (const char* key : kRequiredKeys) {
    if (!r.has(key)) {
      r.fail(key,
             "missing: a scenario must set sim.duration_s, sim.sample_period_s and "
             "trajectory.kind (docs/simulator.md)");
      return;
    }
  }
  const double samples = std::floor(c.sim.duration_s / c.sim.sample_period_s + 1e-9) + 1.0;
  if (samples > static_cast<double>(kMaxSamples)) {
    r.fail("sim.duration_s", format_samples(samples) + " samples of sim.sample_period_s (" +
                                 Reader::format(c.sim.sample_period_s) + " s): at most " +
                                 std::to_string(kMaxSamples) + " per run");
    return;
  }
  if (c.sim.sample_period_s > c.sim.duration_s) {
    r.fail("sim.sample_period_s", "longer than sim.duration_s");
  } else if (c.sim.transient_s >= c.sim.duration_s) {
    r.fail("sim.transient_s", "must be shorter than sim.duration_s");
  } else if (c.trajectory.depth_yaw.ramp_end_s <= c.trajectory.depth_yaw.ramp_start_s) {
    r.fail("trajectory.depth_yaw.ramp_end_s", "must be after trajectory.depth_yaw.ramp_start_s");
  }
  if (!r.ok()) {
    return;
  }
  for (const ControllerKind kind : c.sim.controllers) {
    const control::ConfigError err = control::validate(controller_config(c, kind));
    if (err != control::ConfigError::kOk) {
      r.fail("", "controller '" + std::string(control::to_string(kind)) +
                     "': control::validate() refused the config: " +
                     std::string(control::to_string(err)) + " (check " + keys_for(err) + ")");
      return;
    }
  }
}

std::string num(const double v) {
  if (std::isinf(v)) {
    return v > 0.0 ? "inf" : "-inf";
  }
  // Shortest of 15, 16, 17 significant digits that reads back as the same double.
  char buf[40];
  for (const int digits : {15, 16, 17}) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) {
      break;
    }
  }
  std::string s = buf;
  if (s.find_first_of(".eEn") == std::string::npos) {
    s += ".0";
  }
  return s;
}

std::string vec(const Vec4& v) {
  return "[" + num(v[0]) + ", " + num(v[1]) + ", " + num(v[2]) + ", " + num(v[3]) + "]";
}

/// A TOML basic string that reads back as `s`: quote and backslash escaped, control characters
/// (U+0000..001F, U+007F) as \uXXXX, and every byte that is not part of valid UTF-8 replaced by
/// U+FFFD (so a string built in code, not read from a file, still gives a loadable file).
std::string quoted(const std::string& s) {
  std::string out = "\"";
  std::string_view rest = s;
  while (!rest.empty()) {
    const std::size_t bad = hal::first_invalid_utf8(rest);
    const std::string_view good = rest.substr(0, bad);
    for (const char ch : good) {
      const auto u = static_cast<unsigned char>(ch);
      if (ch == '"' || ch == '\\') {
        out += '\\';
        out += ch;
      } else if (u < 0x20U || u == 0x7FU) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04X", u);
        out += buf;
      } else {
        out += ch;
      }
    }
    if (bad == std::string_view::npos) {
      break;
    }
    out += "\\uFFFD";
    rest.remove_prefix(bad + 1);
  }
  return out + "\"";
}

/// `s` for an error message: bytes outside printable ASCII as \xHH.
std::string printable(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x20U && u < 0x7FU) {
      out += ch;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", u);
      out += buf;
    }
  }
  return out;
}

}  // namespace

std::string to_toml(const ScenarioConfig& c) {
  std::ostringstream o;
  o << "# Resolved scenario '" << c.name << "' (file, --set overrides and defaults).\n";
  o << "description = " << quoted(c.description) << "\n\n[sim]\n";
  o << "duration_s = " << num(c.sim.duration_s) << "\n";
  o << "sample_period_s = " << num(c.sim.sample_period_s) << "\n";
  o << "inner_step_max_s = " << num(c.sim.inner_step_max_s) << "\n";
  o << "transient_s = " << num(c.sim.transient_s) << "\n";
  o << "controllers = [";
  for (std::size_t i = 0; i < c.sim.controllers.size(); ++i) {
    o << (i == 0 ? "" : ", ") << quoted(std::string(control::to_string(c.sim.controllers[i])));
  }
  const control::VehicleParams& p = c.model;
  o << "]\n\n[plant]\n";
  o << "m_u_kg = " << num(p.m_u_kg) << "\nm_v_kg = " << num(p.m_v_kg)
    << "\nm_w_kg = " << num(p.m_w_kg) << "\ni_r_kgm2 = " << num(p.i_r_kgm2) << "\n";
  o << "k_u = " << num(p.k_u) << "\nk_uu = " << num(p.k_uu) << "\nk_v = " << num(p.k_v)
    << "\nk_vv = " << num(p.k_vv) << "\nk_w = " << num(p.k_w) << "\nk_ww = " << num(p.k_ww)
    << "\nk_r = " << num(p.k_r) << "\nk_rr = " << num(p.k_rr) << "\n";
  o << "buoyancy_w_n = " << num(p.buoyancy_w_n) << "\n";
  o << "initial_pose = " << vec(c.initial.pose) << "\n";
  o << "initial_body_vel = " << vec(c.initial.body_vel) << "\n\n[model_error]\n";
  const ModelError& me = c.model_error;
  o << "mass = " << num(me.mass) << "\ndamping = " << num(me.damping) << "\nm_u = " << num(me.m_u)
    << "\nm_v = " << num(me.m_v) << "\nm_w = " << num(me.m_w) << "\ni_r = " << num(me.i_r)
    << "\nk_u = " << num(me.k_u) << "\nk_uu = " << num(me.k_uu) << "\nk_v = " << num(me.k_v)
    << "\nk_vv = " << num(me.k_vv) << "\nk_w = " << num(me.k_w) << "\nk_ww = " << num(me.k_ww)
    << "\nk_r = " << num(me.k_r) << "\nk_rr = " << num(me.k_rr)
    << "\nbuoyancy_w = " << num(me.buoyancy_w) << "\n\n[measurement]\n";
  const MeasurementConfig& mc = c.measurement;
  o << "noise = " << (mc.noise ? "true" : "false") << "\nnoise_seed = " << mc.noise_seed
    << "\nposition_std_m = " << num(mc.position_std_m) << "\ndepth_std_m = " << num(mc.depth_std_m)
    << "\nheading_std_rad = " << num(mc.heading_std_rad)
    << "\nvelocity_std_m_s = " << num(mc.velocity_std_m_s)
    << "\nyaw_rate_std_rad_s = " << num(mc.yaw_rate_std_rad_s) << "\n\n[disturbance]\n";
  const DisturbanceConfig& d = c.disturbance;
  o << "enabled = " << (d.enabled ? "true" : "false") << "\nstart_s = " << num(d.start_s)
    << "\nsurge_n = " << num(d.surge_n) << "\nsway_amplitude_n = " << num(d.sway_amplitude_n)
    << "\nheave_n = " << num(d.heave_n) << "\nyaw_amplitude_nm = " << num(d.yaw_amplitude_nm)
    << "\nfrequency_hz = " << num(d.frequency_hz) << "\n\n[trajectory]\n";
  o << "kind = "
    << (c.trajectory.kind == control::TrajectoryKind::kDepthYaw ? "\"depth_yaw\"" : "\"spiral\"")
    << "\n\n[trajectory.spiral]\n";
  const control::SpiralParams& s = c.trajectory.spiral;
  o << "radius_m = " << num(s.radius_m) << "\nomega_rad_s = " << num(s.omega_rad_s)
    << "\ndescent_m_s = " << num(s.descent_m_s) << "\nheading_mode = "
    << (s.heading_mode == control::HeadingMode::kTangent ? "\"tangent\"" : "\"constant\"")
    << "\nheading_rad = " << num(s.heading_rad) << "\n\n[trajectory.depth_yaw]\n";
  const control::DepthYawParams& y = c.trajectory.depth_yaw;
  o << "depth_start_m = " << num(y.depth_start_m) << "\ndepth_end_m = " << num(y.depth_end_m)
    << "\nramp_start_s = " << num(y.ramp_start_s) << "\nramp_end_s = " << num(y.ramp_end_s)
    << "\nyaw_amplitude_rad = " << num(y.yaw_amplitude_rad)
    << "\nyaw_frequency_hz = " << num(y.yaw_frequency_hz) << "\n\n[gains]\n";
  const control::ControllerConfig& g = c.controller;
  o << "gamma = " << vec(g.gamma) << "\nk1 = " << vec(g.gsta.k1) << "\nk2 = " << vec(g.gsta.k2)
    << "\nmu1 = " << vec(g.gsta.mu1) << "\nmu2 = " << vec(g.gsta.mu2) << "\nmbar = " << vec(g.mbar)
    << "\ndelta = " << vec(g.delta) << "\ntde_delay_s = " << num(g.tde_delay_s)
    << "\nmhat = " << vec(g.mhat) << "\nforce_limit = " << vec(g.force_limit)
    << "\nwindup_tolerance_n = " << num(g.windup_tolerance_n) << "\n\n[gains.pid]\n";
  o << "kp = " << vec(g.pid.kp) << "\nki = " << vec(g.pid.ki) << "\nkd = " << vec(g.pid.kd)
    << "\nintegral_limit = " << vec(g.pid.integral_limit) << "\n\n[gains.tdc]\n";
  o << "kp = " << vec(g.tdc.kp) << "\nkd = " << vec(g.tdc.kd) << "\n";
  return o.str();
}

namespace {
void flatten(const toml::table& t, const std::string& prefix, std::vector<std::string>& out) {
  for (const auto& [k, v] : t) {
    const std::string key =
        prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const toml::table* sub = v.as_table(); sub != nullptr) {
      flatten(*sub, key, out);
    } else {
      std::ostringstream value;
      if (const toml::array* a = v.as_array(); a != nullptr) {
        value << *a;
      } else {
        v.visit([&value](const auto& leaf) { value << leaf; });
      }
      out.push_back(key + "=" + value.str());
    }
  }
}
}  // namespace

bool overrides_from_file(const std::string& path, std::vector<std::string>& out,
                         std::string& error) {
  try {
    const toml::table root = toml::parse_file(path);
    flatten(root, "", out);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << path << ":" << e.source().begin.line << ": " << e.description();
    error = os.str();
    return false;
  }
  return true;
}

std::optional<std::vector<ControllerKind>> parse_controller_list(const std::string_view list,
                                                                 std::string& error) {
  std::vector<ControllerKind> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = list.find(',', start);
    const std::string_view name = list.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    ControllerKind k{};
    if (!control::parse_controller_kind(name, k)) {
      std::string known;
      for (const ControllerKind each : control::kAllControllerKinds) {
        known += (known.empty() ? "" : ", ") + std::string(control::to_string(each));
      }
      error = "unknown controller '" + std::string(name) + "' (known: " + known + ")";
      return std::nullopt;
    }
    for (const ControllerKind seen : out) {
      if (seen == k) {
        error = "controller '" + std::string(name) + "' listed twice";
        return std::nullopt;
      }
    }
    out.push_back(k);
    if (comma == std::string_view::npos) {
      break;
    }
    start = comma + 1;
  }
  return out;
}

control::ControllerConfig controller_config(const ScenarioConfig& scenario,
                                            const ControllerKind kind) {
  control::ControllerConfig cfg = scenario.controller;
  cfg.kind = kind;
  cfg.dt_s = scenario.sim.sample_period_s;
  cfg.model = scenario.model;
  return cfg;
}

control::VehicleParams apply_model_error(const control::VehicleParams& model, const ModelError& e) {
  control::VehicleParams p = model;
  p.m_u_kg *= e.mass * e.m_u;
  p.m_v_kg *= e.mass * e.m_v;
  p.m_w_kg *= e.mass * e.m_w;
  p.i_r_kgm2 *= e.mass * e.i_r;
  p.k_u *= e.damping * e.k_u;
  p.k_uu *= e.damping * e.k_uu;
  p.k_v *= e.damping * e.k_v;
  p.k_vv *= e.damping * e.k_vv;
  p.k_w *= e.damping * e.k_w;
  p.k_ww *= e.damping * e.k_ww;
  p.k_r *= e.damping * e.k_r;
  p.k_rr *= e.damping * e.k_rr;
  p.buoyancy_w_n *= e.buoyancy_w;
  return p;
}

ScenarioLoad load_scenario_text(const std::string_view text, const std::string& source_name,
                                const std::vector<std::string>& overrides) {
  ScenarioLoad result;
  // toml++ 3.3.0 must never see invalid UTF-8 (auv/hal/text_file.hpp): the file, and each --set.
  if (const std::string bad = hal::utf8_error(text); !bad.empty()) {
    result.error = source_name + ": " + bad;
    return result;
  }
  for (const std::string& o : overrides) {
    if (const std::string bad = hal::utf8_error(o); !bad.empty()) {
      result.error = source_name + ": --set: " + bad + " of '" + printable(o) + "'";
      return result;
    }
  }
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source_name << ":" << e.source().begin.line << ":" << e.source().begin.column
       << ": TOML syntax error: " << e.description();
    result.error = os.str();
    return result;
  }
  std::set<std::string> override_keys;
  for (const std::string& o : overrides) {
    std::string key;
    std::string err = apply_override(root, o, key);
    if (!err.empty()) {
      result.error = source_name + ": " + err;
      return result;
    }
    override_keys.insert(key);
  }
  ScenarioConfig cfg;
  cfg.name = stem_of(source_name);
  Reader r(root, source_name, override_keys);
  read_all(r, cfg);
  if (r.ok()) {
    r.check_unknown();
  }
  check_consistency(r, cfg);
  if (!r.ok()) {
    result.error = r.error();
    return result;
  }
  result.config = std::move(cfg);
  return result;
}

ScenarioLoad load_scenario_file(const std::string& path,
                                const std::vector<std::string>& overrides) {
  std::string text;
  std::string error;
  if (!hal::read_text_file(path, text, error)) {
    ScenarioLoad result;
    result.error = error + " (scenario file)";
    return result;
  }
  return load_scenario_text(text, path, overrides);
}

}  // namespace auv::sim
