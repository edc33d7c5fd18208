#include "auv/sim/scenario.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "auv/config/config_schema.hpp"
#include "auv/hal/text_file.hpp"
#include "auv/vehicle/controller_schema.hpp"

namespace auv::sim {

namespace {

namespace cfg = auv::config;
using cfg::closed;
using cfg::Need;
using cfg::one;
using cfg::open_lo;
using control::ControllerKind;
using vehicle::four;

// Bounds of the keys (docs/simulator.md, next to each key): what the code can represent and a
// hovering AUV can do, with a wide margin. [gains], [plant]'s vehicle parameters and
// [trajectory] are auv-fw's tables (auv/vehicle/controller_schema.hpp).
constexpr cfg::Range kForce = closed(-vehicle::kMaxForceN, vehicle::kMaxForceN);
constexpr cfg::Range kMissionTime = closed(0.0, vehicle::kMaxMissionS);

using RootF = cfg::Field<ScenarioConfig>;
constexpr std::array<RootF, 1> kRoot{
    RootF::text("description", [](ScenarioConfig& c) -> std::string& { return c.description; })};

std::string controllers_text(const SimSettings& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.controllers.size(); ++i) {
    out += (i == 0 ? "" : ", ") + cfg::toml_string(control::to_string(s.controllers[i]));
  }
  return out + "]";
}

std::string read_controllers(const toml::node& n, SimSettings& s) {
  const toml::array* a = n.as_array();
  if (a == nullptr) {
    return "must be an array of controller names";
  }
  std::string joined;
  for (const toml::node& e : *a) {
    const std::optional<std::string> name = e.value_exact<std::string>();
    if (!name) {
      return "must be an array of controller names (strings)";
    }
    joined += (joined.empty() ? "" : ",") + *name;
  }
  if (a->empty()) {
    return "empty list: name at least one controller";
  }
  std::string err;
  std::optional<std::vector<ControllerKind>> kinds = parse_controller_list(joined, err);
  if (!kinds) {
    return err;
  }
  s.controllers = std::move(*kinds);
  return {};
}

// What defines the experiment has no default: sim.duration_s, sim.sample_period_s and
// trajectory.kind are required (an empty or truncated file is refused).
using SimF = cfg::Field<SimSettings>;
constexpr std::array<SimF, 5> kSim{
    SimF::number(
        "duration_s", "", open_lo(0.0, kMaxDurationS), [](auto& s) { return one(s.duration_s); },
        Need::kRequired),
    SimF::number(
        "sample_period_s", "", closed(kMinSamplePeriodS, kMaxSamplePeriodS),
        [](auto& s) { return one(s.sample_period_s); }, Need::kRequired),
    SimF::number("inner_step_max_s", "", open_lo(0.0, 1e-3),
                 [](auto& s) { return one(s.inner_step_max_s); }),
    SimF::number("transient_s", "", closed(0.0, kMaxDurationS),
                 [](auto& s) { return one(s.transient_s); }),
    SimF::custom("controllers", "controller names (control::to_string(ControllerKind))",
                 read_controllers, controllers_text),
};

// [plant]: the vehicle parameters (shared with auv-fw's [vehicle]) and the initial state.
using StateF = cfg::Field<PlantState>;
constexpr std::array<StateF, 2> kInitial{
    StateF::array(
        "initial_pose", "m (yaw rad)", closed(-vehicle::kMaxDepthM, vehicle::kMaxDepthM),
        [](auto& p) { return four(p.pose); }, true),
    StateF::array(
        "initial_body_vel", "m/s (yaw rad/s)", closed(-10.0, 10.0),
        [](auto& p) { return four(p.body_vel); }, true),
};

// [model_error] (docs/control.md, "13. Named variants"): the simulated vehicle against the
// controllers' model. The factors are read here and applied once in read_all().
constexpr cfg::Range kMassFactor = open_lo(0.0, 10.0);
constexpr cfg::Range kDampingFactor = closed(0.0, 10.0);
using MeF = cfg::Field<ModelError>;
constexpr std::array<MeF, 15> kModelError{
    MeF::number("mass", "", kMassFactor, [](auto& e) { return one(e.mass); }),
    MeF::number("damping", "", kDampingFactor, [](auto& e) { return one(e.damping); }),
    MeF::number("m_u", "", kMassFactor, [](auto& e) { return one(e.m_u); }),
    MeF::number("m_v", "", kMassFactor, [](auto& e) { return one(e.m_v); }),
    MeF::number("m_w", "", kMassFactor, [](auto& e) { return one(e.m_w); }),
    MeF::number("i_r", "", kMassFactor, [](auto& e) { return one(e.i_r); }),
    MeF::number("k_u", "", kDampingFactor, [](auto& e) { return one(e.k_u); }),
    MeF::number("k_uu", "", kDampingFactor, [](auto& e) { return one(e.k_uu); }),
    MeF::number("k_v", "", kDampingFactor, [](auto& e) { return one(e.k_v); }),
    MeF::number("k_vv", "", kDampingFactor, [](auto& e) { return one(e.k_vv); }),
    MeF::number("k_w", "", kDampingFactor, [](auto& e) { return one(e.k_w); }),
    MeF::number("k_ww", "", kDampingFactor, [](auto& e) { return one(e.k_ww); }),
    MeF::number("k_r", "", kDampingFactor, [](auto& e) { return one(e.k_r); }),
    MeF::number("k_rr", "", kDampingFactor, [](auto& e) { return one(e.k_rr); }),
    MeF::number("buoyancy_w", "", closed(-10.0, 10.0), [](auto& e) { return one(e.buoyancy_w); }),
};

// [measurement] (docs/results.md, "Maps and Monte Carlo"): the direct loop's sensor noise
// (docs/simulator.md, "Measurement noise"); noise = false keeps the ideal measurement.
constexpr cfg::Range kPositionStd = closed(0.0, 100.0);
constexpr cfg::Range kVelocityStd = closed(0.0, 10.0);
constexpr cfg::Range kAngleStd = closed(0.0, 3.141592653589793);
using MsF = cfg::Field<MeasurementConfig>;
constexpr std::array<MsF, 7> kMeasurement{
    MsF::flag("noise", [](MeasurementConfig& m) -> bool& { return m.noise; }),
    MsF::integer(
        "noise_seed", 0, static_cast<std::int64_t>(kMaxNoiseSeed),
        [](const MeasurementConfig& m) { return static_cast<std::int64_t>(m.noise_seed); },
        [](MeasurementConfig& m, std::int64_t v) { m.noise_seed = static_cast<std::uint64_t>(v); }),
    MsF::number("position_std_m", "", kPositionStd, [](auto& m) { return one(m.position_std_m); }),
    MsF::number("depth_std_m", "", kPositionStd, [](auto& m) { return one(m.depth_std_m); }),
    MsF::number("heading_std_rad", "", kAngleStd, [](auto& m) { return one(m.heading_std_rad); }),
    MsF::number("velocity_std_m_s", "", kVelocityStd,
                [](auto& m) { return one(m.velocity_std_m_s); }),
    MsF::number("yaw_rate_std_rad_s", "", kVelocityStd,
                [](auto& m) { return one(m.yaw_rate_std_rad_s); }),
};

using DiF = cfg::Field<DisturbanceConfig>;
constexpr std::array<DiF, 7> kDisturbance{
    DiF::flag("enabled", [](DisturbanceConfig& d) -> bool& { return d.enabled; }),
    DiF::number("start_s", "", kMissionTime, [](auto& d) { return one(d.start_s); }),
    DiF::number("surge_n", "", kForce, [](auto& d) { return one(d.surge_n); }),
    DiF::number("sway_amplitude_n", "", kForce, [](auto& d) { return one(d.sway_amplitude_n); }),
    DiF::number("heave_n", "", kForce, [](auto& d) { return one(d.heave_n); }),
    DiF::number("yaw_amplitude_nm", "", kForce, [](auto& d) { return one(d.yaw_amplitude_nm); }),
    DiF::number("frequency_hz", "", closed(0.0, 10.0), [](auto& d) { return one(d.frequency_hz); }),
};

// [surface] (docs/simulator.md, "Free surface"): the free surface of the plant (FreeSurface,
// plant.hpp).
using SuF = cfg::Field<FreeSurface>;
constexpr std::array<SuF, 4> kSurface{
    SuF::flag("enabled", [](FreeSurface& f) -> bool& { return f.enabled; }),
    SuF::number("z_m", "", closed(-100.0, 100.0), [](auto& f) { return one(f.z_m); }),
    SuF::number("hull_height_m", "", open_lo(0.0, 10.0),
                [](auto& f) { return one(f.hull_height_m); }),
    SuF::number("dry_mass_kg", "", open_lo(0.0, 1.0e4), [](auto& f) { return one(f.dry_mass_kg); }),
};

/// "<source>: key 'gains.k1' (from --set): <what>": the scenario files' wording of an issue.
std::string scenario_message(const std::string& source, const std::set<std::string>& override_keys,
                             const cfg::Issue& i) {
  std::string what = i.what;
  if (i.problem == cfg::Problem::kUnknownKey) {
    what = "unknown key (see docs/simulator.md for the scenario keys)";
  } else if (i.problem == cfg::Problem::kMissing) {
    what =
        "missing: a scenario must set sim.duration_s, sim.sample_period_s and trajectory.kind "
        "(docs/simulator.md)";
  }
  if (i.key.empty()) {
    return source + ": " + what;
  }
  // "gains.k1[2]" came from --set if "gains.k1", "gains" or "gains.k1.x" was set.
  const std::string key = i.key.substr(0, i.key.find('['));
  bool from_set = false;
  for (const std::string& o : override_keys) {
    from_set = from_set || o == key || o.rfind(key + ".", 0) == 0 || key.rfind(o + ".", 0) == 0;
  }
  return source + ": key '" + i.key + "'" + (from_set ? " (from --set)" : "") + ": " + what;
}

void read_model_error(cfg::Reader& r, ModelError& e) {
  r.read("model_error", e, {kModelError});
  if (r.ok() && e.mass * std::max({e.m_u, e.m_v, e.m_w, e.i_r}) > 10.0) {
    r.fail("model_error.mass", "mass times a per-mass factor exceeds 10");
  } else if (r.ok() &&
             e.damping * std::max({e.k_u, e.k_uu, e.k_v, e.k_vv, e.k_w, e.k_ww, e.k_r, e.k_rr}) >
                 10.0) {
    r.fail("model_error.damping", "damping times a per-coefficient factor exceeds 10");
  }
}

void read_all(cfg::Reader& r, ScenarioConfig& c) {
  r.read("", c, {kRoot},
         {"sim", "plant", "surface", "model_error", "measurement", "disturbance", "trajectory",
          "gains"});
  r.read("sim", c.sim, {kSim});
  r.read("plant", c.model, {vehicle::vehicle_params_fields()},
         {"initial_pose", "initial_body_vel"});
  r.read_rows("plant", c.initial, {kInitial});
  r.read("surface", c.surface, {kSurface});
  read_model_error(r, c.model_error);
  c.plant = apply_model_error(c.model, c.model_error);
  r.read("measurement", c.measurement, {kMeasurement});
  r.read("disturbance", c.disturbance, {kDisturbance});
  vehicle::read_trajectory(r, "trajectory", c.trajectory);
  vehicle::read_controller(r, "gains", c.controller, false);
}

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

void check_consistency(cfg::Reader& r, const ScenarioConfig& c) {
  if (!r.ok()) {
    return;
  }
  const double samples = std::floor(c.sim.duration_s / c.sim.sample_period_s + 1e-9) + 1.0;
  if (samples > static_cast<double>(kMaxSamples)) {
    r.fail("sim.duration_s", format_samples(samples) + " samples of sim.sample_period_s (" +
                                 cfg::format_number(c.sim.sample_period_s) + " s): at most " +
                                 std::to_string(kMaxSamples) + " per run");
    return;
  }
  if (c.sim.sample_period_s > c.sim.duration_s) {
    r.fail("sim.sample_period_s", "longer than sim.duration_s");
  } else if (c.sim.transient_s >= c.sim.duration_s) {
    r.fail("sim.transient_s", "must be shorter than sim.duration_s");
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

}  // namespace

std::string to_toml(const ScenarioConfig& c) {
  std::string o = "# Resolved scenario '" + c.name + "' (file, --set overrides and defaults).\n";
  cfg::write(o, std::span<const RootF>(kRoot), c);
  o += "\n[sim]\n";
  cfg::write(o, std::span<const SimF>(kSim), c.sim);
  o += "\n[plant]\n";
  cfg::write(o, vehicle::vehicle_params_fields(), c.model);
  cfg::write(o, std::span<const StateF>(kInitial), c.initial);
  o += "\n[surface]\n";
  cfg::write(o, std::span<const SuF>(kSurface), c.surface);
  o += "\n[model_error]\n";
  cfg::write(o, std::span<const MeF>(kModelError), c.model_error);
  o += "\n[measurement]\n";
  cfg::write(o, std::span<const MsF>(kMeasurement), c.measurement);
  o += "\n[disturbance]\n";
  cfg::write(o, std::span<const DiF>(kDisturbance), c.disturbance);
  o += "\n";
  vehicle::write_trajectory(o, "trajectory", c.trajectory);
  o += "\n";
  vehicle::write_controller(o, "gains", c.controller, false);
  return o;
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
  // Through hal's text file (UTF-8 checked) and cfg::parse_document, like every other TOML file.
  std::string text;
  if (!hal::read_text_file(path, text, error)) {
    return false;
  }
  toml::table root;
  if (!cfg::parse_document(text, root, error)) {
    error = path + ": " + error;
    return false;
  }
  flatten(root, "", out);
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
  // toml++ 3.3.0 must never see invalid UTF-8 (auv/hal/text_file.hpp): the file (checked by
  // parse_named_document), and each --set.
  toml::table root;
  if (!cfg::parse_named_document(text, source_name, root, result.error)) {
    return result;
  }
  for (const std::string& o : overrides) {
    if (const std::string bad = hal::utf8_error(o); !bad.empty()) {
      result.error = source_name + ": --set: " + bad + " of '" + cfg::printable(o) + "'";
      return result;
    }
  }
  std::set<std::string> override_keys;
  for (const std::string& o : overrides) {
    std::string key;
    std::string err = cfg::apply_assignment(root, o, key);
    if (!err.empty()) {
      result.error = source_name + ": " + err;
      return result;
    }
    override_keys.insert(key);
  }
  ScenarioConfig c;
  c.name = std::filesystem::path(source_name).stem().string();
  cfg::Reader r(root, cfg::Presence::kDeclared,
                [&source_name, &override_keys](const cfg::Issue& i) {
                  return scenario_message(source_name, override_keys, i);
                });
  read_all(r, c);
  r.finish();
  check_consistency(r, c);
  if (!r.ok()) {
    result.error = r.error();
    return result;
  }
  result.config = std::move(c);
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
