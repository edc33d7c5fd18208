#include "auv/firmware/config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <initializer_list>
#include <limits>
#include <optional>
#include <sstream>

#include "auv/hal/protocol.hpp"
#include "auv/hal/text_file.hpp"
#include "auv/vehicle/description_toml.hpp"

namespace auv::firmware {
namespace {

std::string fmt_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Bounds of the keys (docs/firmware.md, "Configuration bounds"): what the code can represent
// (every ms -> ns conversion stays far inside int64, every square of a sigma stays finite) and
// what a hovering AUV can do, with a wide margin.
constexpr double kMaxTimeoutMs = 600000.0;  ///< 10 min, as [sensors] and [heartbeat]
constexpr double kMaxMassKg = 1.0e6;        ///< masses, added masses, inertia (kg, kg m^2)
constexpr double kMaxForceN = 1.0e5;        ///< forces: limits, buoyancy, windup tolerance
constexpr double kMaxGain = 1.0e6;          ///< GSTA gains, failsafe PD gains
constexpr double kMaxPidGain = 1.0e7;       ///< PID gains (defaults are up to 8.3e3)
constexpr double kMaxNoise = 1.0e3;         ///< filter sigmas and thresholds (SI units)
constexpr double kMaxDepthM = 11000.0;      ///< deepest ocean
constexpr double kMaxMissionS = 86400.0;    ///< reference times: one day
constexpr double kTwoPi = 6.283185307179586;

enum class Bound : std::uint8_t {
  kAny,       ///< finite
  kPositive,  ///< > 0
  kNonNeg,    ///< >= 0
};

/// Whether the lower end of a number_in() interval is included.
enum class Lower : std::uint8_t { kClosed, kOpen };

/// Reads fields from one table, naming each by its full dotted path in error messages. The first
/// error wins; later calls are no-ops, so a parse function can read everything and check once.
class Reader {
 public:
  Reader(const toml::table* table, std::string path, std::string& error)
      : table_(table), path_(std::move(path)), error_(error) {}

  bool ok() const { return error_.empty(); }
  std::string field(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }
  void fail(const std::string& field_name, const std::string& what) {
    if (ok()) {
      error_ = "config: " + field_name + " " + what;
    }
  }

  /// Refuses any key not in `allowed`.
  void only(std::initializer_list<std::string_view> allowed) {
    if (!ok() || table_ == nullptr) {
      return;
    }
    for (const auto& [key, node] : *table_) {
      bool known = false;
      for (const std::string_view a : allowed) {
        known = known || key.str() == a;
      }
      if (!known) {
        fail(field(key.str()), "is not a known field");
        return;
      }
    }
  }

  const toml::node* node(std::string_view key) {
    if (!ok()) {
      return nullptr;
    }
    const toml::node* n = table_ == nullptr ? nullptr : table_->get(key);
    if (n == nullptr) {
      fail(field(key), "is missing");
    }
    return n;
  }

  Reader sub(std::string_view key) {
    const toml::node* n = node(key);
    const toml::table* t = n == nullptr ? nullptr : n->as_table();
    if (n != nullptr && t == nullptr) {
      fail(field(key), "must be a table");
    }
    return Reader(t, field(key), error_);
  }

  static bool check_bound(double v, Bound b) {
    if (!std::isfinite(v))
      return false;
    switch (b) {
      case Bound::kAny:
        return true;
      case Bound::kPositive:
        return v > 0.0;
      case Bound::kNonNeg:
        return v >= 0.0;
    }
    return false;
  }
  static const char* bound_text(Bound b) {
    switch (b) {
      case Bound::kAny:
        return "must be a finite number";
      case Bound::kPositive:
        return "must be > 0";
      case Bound::kNonNeg:
        return "must be >= 0";
    }
    return "";
  }

  static bool as_number(const toml::node& n, double& out) {
    if (const std::optional<double> f = n.value_exact<double>()) {
      out = *f;
      return true;
    }
    if (const std::optional<std::int64_t> i = n.value_exact<std::int64_t>()) {
      out = static_cast<double>(*i);
      return true;
    }
    return false;
  }

  void number(std::string_view key, double& out, Bound b = Bound::kAny) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    double v = 0.0;
    if (!as_number(*n, v)) {
      fail(field(key), "must be a number");
      return;
    }
    if (!check_bound(v, b)) {
      fail(field(key), std::string(bound_text(b)) + ", got " + fmt_number(v));
      return;
    }
    out = v;
  }

  /// A number in [lo, hi] (in (lo, hi] with Lower::kOpen): what the code can represent and the
  /// vehicle can do. Every bound is documented next to its key in docs/firmware.md.
  void number_in(std::string_view key, double& out, double lo, double hi,
                 Lower lower = Lower::kClosed) {
    double v = out;
    number(key, v, Bound::kAny);
    if (!ok()) {
      return;
    }
    if (!in_bounds(v, lo, hi, lower)) {
      fail(field(key), "must be in " + interval_text(lo, hi, lower) + ", got " + fmt_number(v));
      return;
    }
    out = v;
  }

  static bool in_bounds(double v, double lo, double hi, Lower lower) {
    return (lower == Lower::kOpen ? v > lo : v >= lo) && v <= hi;
  }
  static std::string interval_text(double lo, double hi, Lower lower) {
    return (lower == Lower::kOpen ? "(" : "[") + fmt_number(lo) + ", " + fmt_number(hi) + "]";
  }

  /// A fixed-length array of numbers, each in [lo, hi] (or (lo, hi]).
  template <std::size_t N>
  void numbers_in(std::string_view key, std::array<double, N>& out, double lo, double hi,
                  Lower lower = Lower::kClosed) {
    std::array<double, N> a{};
    numbers(key, a, Bound::kAny);
    if (!ok()) {
      return;
    }
    for (std::size_t i = 0; i < N; ++i) {
      if (!in_bounds(a[i], lo, hi, lower)) {
        fail(field(key) + "[" + std::to_string(i) + "]",
             "must be in " + interval_text(lo, hi, lower) + ", got " + fmt_number(a[i]));
        return;
      }
    }
    out = a;
  }

  void vec4_in(std::string_view key, control::Vec4& out, double lo, double hi,
               Lower lower = Lower::kClosed) {
    std::array<double, 4> a{};
    numbers_in(key, a, lo, hi, lower);
    if (ok()) {
      out << a[0], a[1], a[2], a[3];
    }
  }

  void integer(std::string_view key, int& out, std::int64_t lo, std::int64_t hi) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    const auto* i = n->as_integer();
    if (i == nullptr) {
      fail(field(key), "must be an integer");
      return;
    }
    const std::int64_t v = i->get();
    if (v < lo || v > hi) {
      fail(field(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                           std::to_string(v));
      return;
    }
    out = static_cast<int>(v);
  }

  void boolean(std::string_view key, bool& out) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    const auto* b = n->as_boolean();
    if (b == nullptr) {
      fail(field(key), "must be true or false");
      return;
    }
    out = b->get();
  }

  void string(std::string_view key, std::string& out) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    const auto* s = n->as_string();
    if (s == nullptr) {
      fail(field(key), "must be a string");
      return;
    }
    out = s->get();
  }

  /// A fixed-length array of numbers, each checked against `b`.
  template <std::size_t N>
  void numbers(std::string_view key, std::array<double, N>& out, Bound b) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    const auto* arr = n->as_array();
    if (arr == nullptr || arr->size() != N) {
      fail(field(key), "must be an array of " + std::to_string(N) + " numbers");
      return;
    }
    for (std::size_t i = 0; i < N; ++i) {
      double v = 0.0;
      const std::string item = field(key) + "[" + std::to_string(i) + "]";
      if (!as_number((*arr)[i], v)) {
        fail(item, "must be a number");
        return;
      }
      if (!check_bound(v, b)) {
        fail(item, std::string(bound_text(b)) + ", got " + fmt_number(v));
        return;
      }
      out[i] = v;
    }
  }

  void vec4(std::string_view key, control::Vec4& out, Bound b) {
    std::array<double, 4> a{};
    numbers(key, a, b);
    if (ok()) {
      out << a[0], a[1], a[2], a[3];
    }
  }

  const toml::table* table() const { return table_; }
  const std::string& path() const { return path_; }
  std::string& error() { return error_; }

 private:
  const toml::table* table_;
  std::string path_;
  std::string& error_;
};

void read_loop(Reader r, LoopConfig& c) {
  r.only({"period_ms"});
  r.number_in("period_ms", c.period_ms, 1.0, 1000.0);
}

void read_can(Reader r, CanConfig& c) {
  r.only({"interface"});
  r.string("interface", c.interface);
  if (r.ok() && (c.interface.empty() || c.interface.size() >= 16)) {
    r.fail(
        r.field("interface"),
        "must be \"virtual\" or an interface name of 1-15 characters, got \"" + c.interface + "\"");
  }
}

void read_realtime(Reader r, RealtimeConfig& c) {
  r.only({"lock_memory", "sched_fifo_priority", "cpu"});
  r.boolean("lock_memory", c.lock_memory);
  r.integer("sched_fifo_priority", c.sched_fifo_priority, 0, 99);
  r.integer("cpu", c.cpu, -1, 1023);
}

void read_heartbeat(Reader r, HeartbeatConfig& c) {
  r.only({"period_ms", "topside_timeout_ms", "require_topside", "simulator_timeout_ms",
          "require_simulator"});
  r.number_in("period_ms", c.period_ms, 10.0, 60000.0);
  r.number_in("topside_timeout_ms", c.topside_timeout_ms, 1.0, 600000.0);
  r.boolean("require_topside", c.require_topside);
  r.number_in("simulator_timeout_ms", c.simulator_timeout_ms, 1.0, 600000.0);
  r.boolean("require_simulator", c.require_simulator);
}

void read_plausibility(Reader r, PlausibilityConfig& c) {
  r.only({"depth_min_m", "depth_max_m", "depth_rate_max_m_s", "depth_margin_m", "speed_max_m_s",
          "accel_max_m_s2", "velocity_margin_m_s", "yaw_rate_max_rad_s", "heading_margin_rad",
          "position_max_m", "position_margin_m", "confirm_samples"});
  r.number_in("depth_min_m", c.depth_min_m, -100.0, 100.0);
  r.number_in("depth_max_m", c.depth_max_m, 0.0, 11000.0);
  r.number_in("depth_rate_max_m_s", c.depth_rate_max_m_s, 1e-3, 100.0);
  r.number_in("depth_margin_m", c.depth_margin_m, 0.0, 100.0);
  r.number_in("speed_max_m_s", c.speed_max_m_s, 1e-3, 50.0);
  r.number_in("accel_max_m_s2", c.accel_max_m_s2, 1e-3, 200.0);
  r.number_in("velocity_margin_m_s", c.velocity_margin_m_s, 0.0, 50.0);
  r.number_in("yaw_rate_max_rad_s", c.yaw_rate_max_rad_s, 1e-3, 20.0);
  r.number_in("heading_margin_rad", c.heading_margin_rad, 0.0, 7.0);
  r.number_in("position_max_m", c.position_max_m, 1.0, 1e7);
  r.number_in("position_margin_m", c.position_margin_m, 0.0, 1e4);
  int confirm = static_cast<int>(c.confirm_samples);
  r.integer("confirm_samples", confirm, 1, 10);
  c.confirm_samples = static_cast<std::uint32_t>(confirm);
  if (r.ok() && !(c.depth_max_m > c.depth_min_m)) {
    r.fail(r.field("depth_max_m"), "must be > depth_min_m");
  }
}

void read_sensors(Reader r, FrontEndConfig& c) {
  r.only({"dvl_timeout_ms", "position_timeout_ms", "depth_timeout_ms", "ahrs_timeout_ms",
          "required", "velocity_policy"});
  std::string policy;
  r.string("velocity_policy", policy);
  if (r.ok() && !parse_velocity_policy(policy, c.velocity_policy)) {
    r.fail(r.field("velocity_policy"),
           "must be \"filter\", \"hold\" or \"model\", got \"" + policy + "\"");
  }
  r.number_in("dvl_timeout_ms", c.timeout_ms[0], 1.0, 600000.0);
  r.number_in("position_timeout_ms", c.timeout_ms[1], 1.0, 600000.0);
  r.number_in("depth_timeout_ms", c.timeout_ms[2], 1.0, 600000.0);
  r.number_in("ahrs_timeout_ms", c.timeout_ms[3], 1.0, 600000.0);
  const toml::node* n = r.node("required");
  if (n == nullptr)
    return;
  const auto* arr = n->as_array();
  if (arr == nullptr) {
    r.fail(r.field("required"), "must be an array of sensor names");
    return;
  }
  c.required.fill(false);
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto* s = (*arr)[i].as_string();
    const std::string item = r.field("required") + "[" + std::to_string(i) + "]";
    bool found = false;
    for (std::size_t k = 0; k < kSensorCount && s != nullptr; ++k) {
      if (s->get() == to_string(static_cast<SensorId>(k))) {
        c.required[k] = true;
        found = true;
      }
    }
    if (!found) {
      r.fail(item, "must be one of \"dvl\", \"position\", \"depth\", \"ahrs\"");
      return;
    }
  }
}

void read_failsafe(Reader r, FailsafeConfig& c) {
  r.only({"action", "hold_depth_kp_n_per_m", "hold_depth_kd_n_s_per_m", "hold_depth_max_force_n"});
  std::string action;
  r.string("action", action);
  if (r.ok() && !parse_failsafe_action(action, c.action)) {
    r.fail(r.field("action"), "must be \"zero_thrust\" or \"hold_depth\", got \"" + action + "\"");
  }
  r.number_in("hold_depth_kp_n_per_m", c.hold_depth_kp_n_per_m, 0.0, kMaxGain);
  r.number_in("hold_depth_kd_n_s_per_m", c.hold_depth_kd_n_s_per_m, 0.0, kMaxGain);
  r.number_in("hold_depth_max_force_n", c.hold_depth_max_force_n, 0.0, kMaxForceN, Lower::kOpen);
}

void read_time(Reader r, TimeConfig& c) {
  std::initializer_list<std::string_view> keys = {"sync_period_ms", "dvl", "position", "depth",
                                                  "ahrs"};
  r.only(keys);
  // At most 100 TimeSyncs per second; followers pair TimeSyncs at most 1.5 s apart.
  r.number_in("sync_period_ms", c.sync_period_ms, 10.0, kMaxSyncPeriodMs);
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    Reader s = r.sub(to_string(static_cast<SensorId>(i)));
    s.only({"stamp", "receive_latency_ms"});
    SensorStampConfig& st = c.stamp[i];
    std::string source;
    s.string("stamp", source);
    if (s.ok() && !parse_stamp_source(source, st.source)) {
      s.fail(s.field("stamp"), "must be \"sensor\" or \"receive\", got \"" + source + "\"");
    }
    s.number_in("receive_latency_ms", st.receive_latency_ms, 0.0, 10000.0);
  }
}

void read_controller(Reader r, control::ControllerConfig& c) {
  r.only({"kind", "gamma", "k1", "k2", "mu1", "mu2", "mbar", "delta", "tde_delay_ms", "mhat",
          "force_limit", "windup_tolerance_n", "pid"});
  std::string kind;
  r.string("kind", kind);
  if (r.ok() && !control::parse_controller_kind(kind, c.kind)) {
    r.fail(r.field("kind"),
           "must be \"full_model\", \"nominal_gsta\", \"gsta_tde\", \"pid\", "
           "\"gsta_known_inertia\" or \"tdc\", got \"" +
               kind + "\"");
  }
  r.vec4_in("gamma", c.gamma, 0.0, kMaxGain, Lower::kOpen);
  r.vec4_in("k1", c.gsta.k1, 0.0, kMaxGain, Lower::kOpen);
  r.vec4_in("k2", c.gsta.k2, 0.0, kMaxGain, Lower::kOpen);
  r.vec4_in("mu1", c.gsta.mu1, 0.0, kMaxGain);
  r.vec4_in("mu2", c.gsta.mu2, 0.0, kMaxGain);
  r.vec4_in("mbar", c.mbar, 0.0, kMaxMassKg, Lower::kOpen);
  r.vec4_in("delta", c.delta, 0.0, 1.0);
  double delay_ms = 0.0;
  r.number_in("tde_delay_ms", delay_ms, 0.0, 10000.0, Lower::kOpen);
  c.tde_delay_s = delay_ms * 1e-3;
  r.vec4_in("mhat", c.mhat, 0.0, kMaxMassKg);
  r.vec4_in("force_limit", c.force_limit, 0.0, kMaxForceN);
  r.number_in("windup_tolerance_n", c.windup_tolerance_n, 0.0, kMaxForceN);
  Reader pid = r.sub("pid");
  pid.only({"kp", "ki", "kd", "integral_limit"});
  pid.vec4_in("kp", c.pid.kp, 0.0, kMaxPidGain);
  pid.vec4_in("ki", c.pid.ki, 0.0, kMaxPidGain);
  pid.vec4_in("kd", c.pid.kd, 0.0, kMaxPidGain);
  pid.vec4_in("integral_limit", c.pid.integral_limit, 0.0, 1e6, Lower::kOpen);
}

void read_heading_mode(Reader& r, control::HeadingMode& m) {
  std::string s;
  r.string("heading_mode", s);
  if (!r.ok())
    return;
  if (s == "constant") {
    m = control::HeadingMode::kConstant;
  } else if (s == "tangent") {
    m = control::HeadingMode::kTangent;
  } else {
    r.fail(r.field("heading_mode"), "must be \"constant\" or \"tangent\", got \"" + s + "\"");
  }
}

void read_trajectory(Reader r, control::TrajectoryConfig& c) {
  r.only({"kind", "spiral", "depth_yaw"});
  std::string kind;
  r.string("kind", kind);
  if (r.ok()) {
    if (kind == "spiral") {
      c.kind = control::TrajectoryKind::kSpiral;
    } else if (kind == "depth_yaw") {
      c.kind = control::TrajectoryKind::kDepthYaw;
    } else {
      r.fail(r.field("kind"), "must be \"spiral\" or \"depth_yaw\", got \"" + kind + "\"");
    }
  }
  Reader s = r.sub("spiral");
  s.only({"radius_m", "omega_rad_s", "descent_m_s", "heading_mode", "heading_rad"});
  s.number_in("radius_m", c.spiral.radius_m, 0.0, 1000.0);
  s.number_in("omega_rad_s", c.spiral.omega_rad_s, -10.0, 10.0);
  s.number_in("descent_m_s", c.spiral.descent_m_s, -10.0, 10.0);
  read_heading_mode(s, c.spiral.heading_mode);
  s.number_in("heading_rad", c.spiral.heading_rad, -kTwoPi, kTwoPi);
  Reader d = r.sub("depth_yaw");
  d.only({"depth_start_m", "depth_end_m", "ramp_start_s", "ramp_end_s", "yaw_amplitude_rad",
          "yaw_frequency_hz"});
  d.number_in("depth_start_m", c.depth_yaw.depth_start_m, -kMaxDepthM, kMaxDepthM);
  d.number_in("depth_end_m", c.depth_yaw.depth_end_m, -kMaxDepthM, kMaxDepthM);
  d.number_in("ramp_start_s", c.depth_yaw.ramp_start_s, 0.0, kMaxMissionS);
  d.number_in("ramp_end_s", c.depth_yaw.ramp_end_s, 0.0, kMaxMissionS);
  d.number_in("yaw_amplitude_rad", c.depth_yaw.yaw_amplitude_rad, -kTwoPi, kTwoPi);
  d.number_in("yaw_frequency_hz", c.depth_yaw.yaw_frequency_hz, 0.0, 10.0);
  if (d.ok() && c.depth_yaw.ramp_end_s <= c.depth_yaw.ramp_start_s) {
    d.fail(d.field("ramp_end_s"), "must be > ramp_start_s (" +
                                      fmt_number(c.depth_yaw.ramp_start_s) + "), got " +
                                      fmt_number(c.depth_yaw.ramp_end_s));
  }
}

void read_navigation(Reader r, NavFilterConfig& c) {
  r.only({"fusion_delay_ms",
          "imu_max_rate_hz",
          "imu_timeout_ms",
          "heading_fusion_period_ms",
          "accel_noise_m_s2_rt_hz",
          "accel_missing_noise_m_s2_rt_hz",
          "accel_bias_noise_m_s3_rt_hz",
          "gyro_noise_rad_s_rt_hz",
          "gyro_bias_noise_rad_s2_rt_hz",
          "position_noise_m_rt_s",
          "dvl_noise_m_s",
          "position_noise_m",
          "depth_noise_m",
          "heading_noise_rad",
          "gate_nis",
          "gate_reset_ms",
          "init_velocity_m_s",
          "init_accel_bias_m_s2",
          "init_gyro_bias_rad_s",
          "position_degraded_m",
          "position_stale_m",
          "velocity_degraded_m_s",
          "velocity_stale_m_s",
          "dvl_aid_timeout_ms"});
  r.number_in("fusion_delay_ms", c.fusion_delay_ms, 1.0, 2000.0);
  r.number_in("imu_max_rate_hz", c.imu_max_rate_hz, 1.0, 2000.0);
  r.number_in("imu_timeout_ms", c.imu_timeout_ms, 1.0, kMaxTimeoutMs);
  r.number_in("heading_fusion_period_ms", c.heading_fusion_period_ms, 0.0, kMaxTimeoutMs);
  r.number_in("accel_noise_m_s2_rt_hz", c.accel_noise_m_s2_rt_hz, 0.0, kMaxNoise);
  r.number_in("accel_missing_noise_m_s2_rt_hz", c.accel_missing_noise_m_s2_rt_hz, 0.0, kMaxNoise);
  r.number_in("accel_bias_noise_m_s3_rt_hz", c.accel_bias_noise_m_s3_rt_hz, 0.0, kMaxNoise);
  r.number_in("gyro_noise_rad_s_rt_hz", c.gyro_noise_rad_s_rt_hz, 0.0, kMaxNoise);
  r.number_in("gyro_bias_noise_rad_s2_rt_hz", c.gyro_bias_noise_rad_s2_rt_hz, 0.0, kMaxNoise);
  r.number_in("position_noise_m_rt_s", c.position_noise_m_rt_s, 0.0, kMaxNoise);
  r.number_in("dvl_noise_m_s", c.dvl_noise_m_s, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("position_noise_m", c.position_noise_m, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("depth_noise_m", c.depth_noise_m, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("heading_noise_rad", c.heading_noise_rad, 0.0, kMaxNoise, Lower::kOpen);
  r.numbers_in("gate_nis", c.gate_nis, 0.0, 1e6, Lower::kOpen);
  r.number_in("gate_reset_ms", c.gate_reset_ms, 1.0, kMaxTimeoutMs);
  r.number_in("init_velocity_m_s", c.init_velocity_m_s, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("init_accel_bias_m_s2", c.init_accel_bias_m_s2, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("init_gyro_bias_rad_s", c.init_gyro_bias_rad_s, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("position_degraded_m", c.position_degraded_m, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("position_stale_m", c.position_stale_m, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("velocity_degraded_m_s", c.velocity_degraded_m_s, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("velocity_stale_m_s", c.velocity_stale_m_s, 0.0, kMaxNoise, Lower::kOpen);
  r.number_in("dvl_aid_timeout_ms", c.dvl_aid_timeout_ms, 1.0, kMaxTimeoutMs);
}

void read_allocation(Reader r, AllocationConfig& c, ThrusterModelConfig& m) {
  r.only({"saturation", "thruster_time_constant_s", "telemetry_timeout_ms", "use_telemetry",
          "lag_compensation"});
  r.boolean("lag_compensation", m.lag_compensation);
  r.number_in("thruster_time_constant_s", m.time_constant_s, 0.0, 10.0);
  r.number_in("telemetry_timeout_ms", m.telemetry_timeout_ms, 1.0, 60000.0);
  r.boolean("use_telemetry", m.use_telemetry);
  std::string s;
  r.string("saturation", s);
  if (!r.ok())
    return;
  if (s == "scale") {
    c.saturation = SaturationStrategy::kScale;
  } else if (s == "clip") {
    c.saturation = SaturationStrategy::kClip;
  } else {
    r.fail(r.field("saturation"), "must be \"scale\" or \"clip\", got \"" + s + "\"");
  }
}

// [authority] (command_authority.hpp; docs/protocol.md, "Command authority").
void read_authority(Reader r, AuthorityConfig& c) {
  r.only({"nonce_seed", "challenge_validity_ms", "mac_key", "freshness_window_ms"});
  const toml::node* n = r.node("nonce_seed");
  if (n != nullptr) {
    const auto* i = n->as_integer();
    if (i == nullptr || i->get() < 0) {
      r.fail(r.field("nonce_seed"),
             "must be an integer >= 0 (0 = seed from the OS), got " +
                 (i == nullptr ? std::string("a non-integer") : std::to_string(i->get())));
    } else {
      c.nonce_seed = static_cast<std::uint64_t>(i->get());
    }
  }
  // The confirm's deadline travels in CommandReply.validity (16 bits of ms).
  r.number_in("challenge_validity_ms", c.challenge_validity_ms, 50.0, 60000.0);
  // The freshness signal carries 12 bits of ms: the receiver rebuilds it within +-2048 ms.
  r.number_in("freshness_window_ms", c.freshness_window_ms, 1.0, 2000.0);
  std::string key;
  r.string("mac_key", key);
  if (!r.ok()) {
    return;
  }
  c.authenticated = !key.empty();
  if (c.authenticated) {
    const std::optional<hal::auth::Key> k = hal::auth::parse_key_hex(key);
    if (!k) {
      r.fail(r.field("mac_key"),
             "must be \"\" (plain mode) or 32 hex digits (a 128-bit key), got " +
                 std::to_string(key.size()) + " characters");
      return;
    }
    c.key = *k;
  }
}

/// What the vehicle can physically do with its thrusters, per axis u, v, w, r: the largest
/// generalized force (every thruster at its limit, signed to help), the terminal speed where the
/// damping k q + k_qq q^2 balances it, and the acceleration from rest, F / m.
struct VehicleCapability {
  std::array<double, 4> force{};
  std::array<double, 4> terminal{};
  std::array<double, 4> accel{};
};

VehicleCapability vehicle_capability(const control::VehicleParams& v, const AllocationConfig& a) {
  VehicleCapability c;
  for (std::size_t j = 0; j < a.count; ++j) {
    const ThrusterSpec& t = a.thrusters[j];
    const std::array<double, 4> column{t.direction[0], t.direction[1], t.direction[2],
                                       t.x_m * t.direction[1] - t.y_m * t.direction[0]};
    for (std::size_t i = 0; i < 4; ++i) {
      c.force[i] += std::abs(column[i]) * t.max_thrust_n;
    }
  }
  const std::array<double, 4> k{v.k_u, v.k_v, v.k_w, v.k_r};
  const std::array<double, 4> kk{v.k_uu, v.k_vv, v.k_ww, v.k_rr};
  const std::array<double, 4> m{v.m_u_kg, v.m_v_kg, v.m_w_kg, v.i_r_kgm2};
  for (std::size_t i = 0; i < 4; ++i) {
    const double f = c.force[i];
    c.terminal[i] = kk[i] > 0.0 ? (-k[i] + std::sqrt(k[i] * k[i] + 4.0 * kk[i] * f)) / (2.0 * kk[i])
                    : k[i] > 0.0 ? f / k[i]
                                 : std::numeric_limits<double>::infinity();
    c.accel[i] = f / m[i];
  }
  return c;
}

/// The envelope must hold everything the vehicle can do: a limit below it would refuse real
/// motion exactly when the vehicle is moving hardest. First offending key, with the figure.
void check_plausibility_against_vehicle(Reader& root, const FirmwareConfig& cfg) {
  const VehicleCapability c = vehicle_capability(cfg.controller.model, cfg.allocation);
  const PlausibilityConfig& p = cfg.sensors.plausibility;
  const auto refuse = [&](const char* key, double value, double can, const char* what) {
    root.fail("plausibility." + std::string(key),
              "= " + fmt_number(value) + " is below what the vehicle can do with its thrusters (" +
                  what + " " + fmt_number(can) + "): real motion would be refused");
  };
  // Beyond a sensor's signal range a reading is clipped (and refused as such), so the envelope
  // needs to reach only as far as the sensor can report.
  namespace tables = hal::proto::tables;
  const double speed = std::min(std::max({c.terminal[0], c.terminal[1], c.terminal[2]}),
                                tables::kDvlVelocity[2].max);
  const double accel =
      std::min(std::max({c.accel[0], c.accel[1], c.accel[2]}), tables::kAhrsMotion[2].max);
  const double yaw_rate = std::min(c.terminal[3], tables::kAhrs[3].max);
  if (p.speed_max_m_s < speed) {
    refuse("speed_max_m_s", p.speed_max_m_s, speed, "terminal speed within the DVL's range, m/s");
  } else if (p.accel_max_m_s2 < accel) {
    refuse("accel_max_m_s2", p.accel_max_m_s2, accel,
           "acceleration within the AHRS's range, m/s^2");
  } else if (p.depth_rate_max_m_s < c.terminal[2]) {
    refuse("depth_rate_max_m_s", p.depth_rate_max_m_s, c.terminal[2], "heave terminal speed, m/s");
  } else if (p.yaw_rate_max_rad_s < yaw_rate) {
    refuse("yaw_rate_max_rad_s", p.yaw_rate_max_rad_s, yaw_rate,
           "terminal yaw rate within the AHRS's range, rad/s");
  }
}

}  // namespace

bool parse_config(std::string_view toml_text, FirmwareConfig& out, std::string& error) {
  error.clear();
  // toml++ 3.3.0 must never see invalid UTF-8 (auv/hal/text_file.hpp).
  if (const std::string bad = hal::utf8_error(toml_text); !bad.empty()) {
    error = "config: " + bad;
    return false;
  }
  toml::table root;
  try {
    root = toml::parse(toml_text);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    error = "config: TOML syntax error at line " + std::to_string(where.line) + ", column " +
            std::to_string(where.column) + ": " + std::string(e.description());
    return false;
  }
  FirmwareConfig cfg;
  Reader r(&root, "", error);
  r.only({"loop", "can", "realtime", "heartbeat", "sensors", "plausibility", "navigation",
          "failsafe", "time", "vehicle", "controller", "trajectory", "allocation", "thrusters",
          "authority"});
  read_loop(r.sub("loop"), cfg.loop);
  read_can(r.sub("can"), cfg.can);
  read_realtime(r.sub("realtime"), cfg.realtime);
  read_heartbeat(r.sub("heartbeat"), cfg.heartbeat);
  read_sensors(r.sub("sensors"), cfg.sensors);
  read_plausibility(r.sub("plausibility"), cfg.sensors.plausibility);
  read_navigation(r.sub("navigation"), cfg.sensors.nav);
  read_failsafe(r.sub("failsafe"), cfg.failsafe);
  read_time(r.sub("time"), cfg.time);
  // [vehicle] and [[thrusters]]: the vehicle description, read as every program reads it.
  if (r.ok()) {
    (void)vehicle::read_vehicle(root, cfg.controller.model, error);
  }
  read_controller(r.sub("controller"), cfg.controller);
  read_trajectory(r.sub("trajectory"), cfg.trajectory);
  read_allocation(r.sub("allocation"), cfg.allocation, cfg.thruster_model);
  if (r.ok()) {
    (void)vehicle::read_thrusters(root, cfg.allocation, cfg.thruster_names, error);
  }
  read_authority(r.sub("authority"), cfg.authority);
  if (r.ok()) {
    check_plausibility_against_vehicle(r, cfg);
  }
  if (!r.ok()) {
    return false;
  }
  cfg.controller.dt_s = cfg.loop.period_ms * 1e-3;
  cfg.sensors.model = cfg.controller.model;
  cfg.sensors.period_s = cfg.loop.period_ms * 1e-3;
  if (const std::string_view bad = nav_config_error(cfg.sensors.nav, cfg.sensors.period_s);
      !bad.empty()) {
    error = "config: navigation." + std::string(bad) +
            " refused (out of range, or fusion_delay_ms and imu_max_rate_hz need more than the "
            "filter's fixed " +
            std::to_string(kNavMeasCapacity) + "-sample buffers)";
    return false;
  }
  const control::ConfigError ce = control::validate(cfg.controller);
  if (ce != control::ConfigError::kOk) {
    error =
        "config: controller refused by control::validate: " + std::string(control::to_string(ce)) +
        " (loop.period_ms = " + fmt_number(cfg.loop.period_ms) +
        ", controller.tde_delay_ms = " + fmt_number(cfg.controller.tde_delay_s * 1e3) + ")";
    return false;
  }
  out = std::move(cfg);
  return true;
}

bool load_config(const std::string& path, FirmwareConfig& out, std::string& error) {
  std::string text;
  if (!hal::read_text_file(path, text, error)) {
    error = "config: " + error;
    return false;
  }
  return parse_config(text, out, error);
}

}  // namespace auv::firmware
