#include "auv/sim/can_node/node_config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <initializer_list>
#include <optional>
#include <sstream>

#include "auv/hal/text_file.hpp"

namespace auv::sim::can_node {
namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Bounds (docs/simulator.md, "Node config bounds"). Every ms or s value becomes int64 ns in
// sim_can_node.cpp; these keep each conversion, and each sum of them, far inside int64.
constexpr double kMinTickMs = 0.1;
constexpr double kMaxTickMs = 1000.0;
constexpr double kMinRateHz = 0.01;     ///< one sample per 100 s
constexpr double kMaxRateHz = 10000.0;  ///< and at most one per tick (check_period)
constexpr double kMaxLatencyMs = 10000.0;
constexpr double kMaxNoise = 1.0e3;  ///< sigmas, SI units
constexpr double kMaxTimeoutMs = 600000.0;
constexpr double kMaxScriptS = 86400.0;  ///< scripted times; negative = never
constexpr double kMaxOffsetMs = 86400000.0;

class Section {
 public:
  Section(const toml::table& root, std::string_view name, std::string& error)
      : name_(name), error_(error) {
    if (!error_.empty())
      return;
    const toml::node* n = root.get(name);
    table_ = n == nullptr ? nullptr : n->as_table();
    if (table_ == nullptr) {
      error_ = "node config: [" + std::string(name) + "] is missing or not a table";
    }
  }
  void only(std::initializer_list<std::string_view> keys) {
    if (!error_.empty() || table_ == nullptr)
      return;
    for (const auto& [k, v] : *table_) {
      bool known = false;
      for (const auto key : keys)
        known = known || k.str() == key;
      if (!known) {
        fail(k.str(), "is not a known field");
        return;
      }
    }
  }
  /// kind: 0 any finite, 1 > 0, 2 >= 0
  void number(std::string_view key, double& out, int kind) {
    if (!error_.empty() || table_ == nullptr)
      return;
    const toml::node* n = table_->get(key);
    if (n == nullptr) {
      fail(key, "is missing");
      return;
    }
    std::optional<double> v = n->value_exact<double>();
    if (!v) {
      if (const std::optional<std::int64_t> i = n->value_exact<std::int64_t>()) {
        v = static_cast<double>(*i);
      }
    }
    if (!v) {
      fail(key, "must be a number");
      return;
    }
    const bool ok =
        std::isfinite(*v) && (kind == 0 || (kind == 1 && *v > 0.0) || (kind == 2 && *v >= 0.0));
    if (!ok) {
      fail(key, std::string(kind == 1   ? "must be > 0"
                            : kind == 2 ? "must be >= 0"
                                        : "must be finite") +
                    ", got " + fmt(*v));
      return;
    }
    out = *v;
  }
  /// A number in [lo, hi] ((lo, hi] with open_lo): what the code can represent and the simulated
  /// vehicle can do (docs/simulator.md, "Node config bounds").
  void number_in(std::string_view key, double& out, double lo, double hi, bool open_lo = false) {
    double v = out;
    number(key, v, 0);
    if (!error_.empty() || table_ == nullptr)
      return;
    if (!((open_lo ? v > lo : v >= lo) && v <= hi)) {
      fail(key, "must be in " + std::string(open_lo ? "(" : "[") + fmt(lo) + ", " + fmt(hi) +
                    "], got " + fmt(v));
      return;
    }
    out = v;
  }
  void boolean(std::string_view key, bool& out) {
    if (!error_.empty() || table_ == nullptr)
      return;
    const toml::node* n = table_->get(key);
    const std::optional<bool> b = n == nullptr ? std::nullopt : n->value_exact<bool>();
    if (!b) {
      fail(key, n == nullptr ? "is missing" : "must be true or false");
      return;
    }
    out = *b;
  }
  void integer(std::string_view key, std::uint64_t& out) {
    if (!error_.empty() || table_ == nullptr)
      return;
    const toml::node* n = table_->get(key);
    const std::optional<std::int64_t> i =
        n == nullptr ? std::nullopt : n->value_exact<std::int64_t>();
    if (!i || *i < 0) {
      fail(key, n == nullptr ? "is missing" : "must be an integer >= 0");
      return;
    }
    out = static_cast<std::uint64_t>(*i);
  }
  /// An array of sensor names ("dvl", "position", "depth", "ahrs"), as flags in that order.
  void sensors(std::string_view key, std::array<bool, 4>& out) {
    if (!error_.empty() || table_ == nullptr)
      return;
    const toml::node* n = table_->get(key);
    const toml::array* arr = n == nullptr ? nullptr : n->as_array();
    if (arr == nullptr) {
      fail(key, n == nullptr ? "is missing" : "must be an array of sensor names");
      return;
    }
    constexpr std::array<std::string_view, 4> kNames{"dvl", "position", "depth", "ahrs"};
    out.fill(false);
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const std::optional<std::string_view> s = (*arr)[i].value<std::string_view>();
      bool found = false;
      for (std::size_t k = 0; k < kNames.size() && s; ++k) {
        if (*s == kNames[k]) {
          out[k] = true;
          found = true;
        }
      }
      if (!found) {
        fail(std::string(key) + "[" + std::to_string(i) + "]",
             "must be one of \"dvl\", \"position\", \"depth\", \"ahrs\"");
        return;
      }
    }
  }
  /// A 128-bit key as 32 hex digits, or "" (none).
  void key(std::string_view name, bool& present, hal::auth::Key& out) {
    if (!error_.empty() || table_ == nullptr)
      return;
    const toml::node* n = table_->get(name);
    const std::optional<std::string_view> s =
        n == nullptr ? std::nullopt : n->value<std::string_view>();
    if (!s) {
      fail(name, n == nullptr ? "is missing" : "must be a string");
      return;
    }
    present = !s->empty();
    if (!present)
      return;
    const std::optional<hal::auth::Key> k = hal::auth::parse_key_hex(*s);
    if (!k) {
      fail(name, "must be \"\" or 32 hex digits (a 128-bit key), got " + std::to_string(s->size()) +
                     " characters");
      return;
    }
    out = *k;
  }
  void timing(SensorTiming& t) {
    number_in("rate_hz", t.rate_hz, kMinRateHz, kMaxRateHz);
    number_in("latency_ms", t.latency_ms, 0.0, kMaxLatencyMs);
  }
  void fail(std::string_view key, const std::string& what) {
    if (error_.empty()) {
      error_ = "node config: " + name_ + "." + std::string(key) + " " + what;
    }
  }

 private:
  std::string name_;
  std::string& error_;
  const toml::table* table_ = nullptr;
};

/// A sensor samples at most once per tick: its period must be at least clock.tick_ms. Periods need
/// not be whole ticks (samples snap to the tick at or after their ideal instant).
void check_period(const SensorTiming& t, double tick_ms, std::string_view name,
                  std::string& error) {
  if (!error.empty())
    return;
  const double period_ms = 1000.0 / t.rate_hz;
  if (!(period_ms >= tick_ms * (1.0 - 1e-12))) {
    error = "node config: " + std::string(name) + ".rate_hz = " + fmt(t.rate_hz) +
            " Hz gives a period of " + fmt(period_ms) + " ms, shorter than clock.tick_ms (" +
            fmt(tick_ms) + " ms): at most " + fmt(1000.0 / tick_ms) + " Hz";
  }
}

}  // namespace

bool parse_node_config(std::string_view text, NodeConfig& out, std::string& error) {
  error.clear();
  // toml++ 3.3.0 must never see invalid UTF-8 (auv/hal/text_file.hpp).
  if (const std::string bad = hal::utf8_error(text); !bad.empty()) {
    error = "node config: " + bad;
    return false;
  }
  toml::table root;
  try {
    root = toml::parse(text);
  } catch (const toml::parse_error& e) {
    error = "node config: TOML syntax error at line " + std::to_string(e.source().begin.line) +
            ": " + std::string(e.description());
    return false;
  }
  for (const auto& [k, v] : root) {
    const std::string_view key = k.str();
    if (key != "clock" && key != "dvl" && key != "position" && key != "depth" && key != "ahrs" &&
        key != "thrusters" && key != "heartbeat" && key != "topside" && key != "noise" &&
        key != "time") {
      error = "node config: [" + std::string(key) + "] is not a known section";
      return false;
    }
  }
  NodeConfig c;
  Section clock(root, "clock", error);
  clock.only({"tick_ms"});
  clock.number_in("tick_ms", c.tick_ms, kMinTickMs, kMaxTickMs);
  Section dvl(root, "dvl", error);
  dvl.only({"rate_hz", "latency_ms", "noise_m_s", "ping_ms", "dropout_start_s", "dropout_end_s"});
  dvl.timing(c.dvl);
  dvl.number_in("noise_m_s", c.dvl_noise_m_s, 0.0, kMaxNoise);
  dvl.number_in("ping_ms", c.dvl_ping_ms, 0.0, kMaxLatencyMs);
  dvl.number_in("dropout_start_s", c.dvl_dropout_start_s, -kMaxScriptS, kMaxScriptS);
  dvl.number_in("dropout_end_s", c.dvl_dropout_end_s, -kMaxScriptS, kMaxScriptS);
  Section pos(root, "position", error);
  pos.only({"rate_hz", "latency_ms", "noise_m", "drops_with_dvl"});
  pos.timing(c.position);
  pos.number_in("noise_m", c.position_noise_m, 0.0, kMaxNoise);
  pos.boolean("drops_with_dvl", c.position_drops_with_dvl);
  Section depth(root, "depth", error);
  depth.only({"rate_hz", "latency_ms", "noise_m"});
  depth.timing(c.depth);
  depth.number_in("noise_m", c.depth_noise_m, 0.0, kMaxNoise);
  Section ahrs(root, "ahrs", error);
  ahrs.only({"rate_hz", "latency_ms", "heading_noise_rad", "yaw_rate_noise_rad_s",
             "yaw_rate_bias_rad_s", "yaw_rate_bias_walk_rad_s_rt_s", "accel", "accel_noise_m_s2",
             "accel_bias_m_s2", "accel_bias_walk_m_s2_rt_s"});
  ahrs.timing(c.ahrs);
  ahrs.number_in("heading_noise_rad", c.heading_noise_rad, 0.0, kMaxNoise);
  ahrs.number_in("yaw_rate_noise_rad_s", c.yaw_rate_noise_rad_s, 0.0, kMaxNoise);
  ahrs.number_in("yaw_rate_bias_rad_s", c.yaw_rate_bias_rad_s, 0.0, kMaxNoise);
  ahrs.number_in("yaw_rate_bias_walk_rad_s_rt_s", c.yaw_rate_bias_walk_rad_s_rt_s, 0.0, kMaxNoise);
  ahrs.boolean("accel", c.accel_enabled);
  ahrs.number_in("accel_noise_m_s2", c.accel_noise_m_s2, 0.0, kMaxNoise);
  ahrs.number_in("accel_bias_m_s2", c.accel_bias_m_s2, 0.0, kMaxNoise);
  ahrs.number_in("accel_bias_walk_m_s2_rt_s", c.accel_bias_walk_m_s2_rt_s, 0.0, kMaxNoise);
  Section thr(root, "thrusters", error);
  thr.only({"time_constant_s", "esc_setpoint_timeout_ms", "telemetry_period_ms"});
  thr.number_in("time_constant_s", c.thruster_time_constant_s, 0.0, 10.0, true);
  thr.number_in("esc_setpoint_timeout_ms", c.esc_setpoint_timeout_ms, 1.0, kMaxTimeoutMs);
  thr.number_in("telemetry_period_ms", c.thruster_telemetry_period_ms, 1.0, kMaxTimeoutMs);
  Section hb(root, "heartbeat", error);
  hb.only({"period_ms", "stop_at_s", "topside"});
  hb.number_in("period_ms", c.heartbeat_period_ms, 10.0, 60000.0);
  hb.number_in("stop_at_s", c.heartbeat_stop_s, -kMaxScriptS, kMaxScriptS);
  hb.boolean("topside", c.topside_heartbeat);
  Section top(root, "topside", error);
  top.only({"arm_at_s", "start_trajectory_at_s", "mac_key"});
  top.number_in("arm_at_s", c.arm_at_s, -kMaxScriptS, kMaxScriptS);
  top.number_in("start_trajectory_at_s", c.start_trajectory_at_s, -kMaxScriptS, kMaxScriptS);
  top.key("mac_key", c.authenticated, c.mac_key);
  Section noise(root, "noise", error);
  noise.only({"seed"});
  noise.integer("seed", c.noise_seed);
  Section time(root, "time", error);
  time.only({"follow_time_sync", "free_running", "free_running_offset_ms"});
  time.boolean("follow_time_sync", c.follow_time_sync);
  time.sensors("free_running", c.free_running);
  time.number_in("free_running_offset_ms", c.free_running_offset_ms, -kMaxOffsetMs, kMaxOffsetMs);
  check_period(c.dvl, c.tick_ms, "dvl", error);
  check_period(c.position, c.tick_ms, "position", error);
  check_period(c.depth, c.tick_ms, "depth", error);
  check_period(c.ahrs, c.tick_ms, "ahrs", error);
  if (error.empty() && c.dvl_ping_ms > 64.0 * c.tick_ms) {
    error = "node config: dvl.ping_ms = " + fmt(c.dvl_ping_ms) + " is longer than 64 ticks (" +
            fmt(64.0 * c.tick_ms) + " ms)";
  }
  if (!error.empty()) {
    return false;
  }
  out = c;
  return true;
}

bool load_node_config(const std::string& path, NodeConfig& out, std::string& error) {
  std::string text;
  if (!hal::read_text_file(path, text, error)) {
    error = "node config: " + error;
    return false;
  }
  return parse_node_config(text, out, error);
}

}  // namespace auv::sim::can_node
