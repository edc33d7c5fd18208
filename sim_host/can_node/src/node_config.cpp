#include "auv/sim/can_node/node_config.hpp"

#include <toml++/toml.h>

#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#include "auv/config/config_schema.hpp"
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

namespace cfg = auv::config;
using cfg::closed;
using cfg::one;
using cfg::open_lo;
using F = cfg::Field<NodeConfig>;

constexpr cfg::Range kRate = closed(kMinRateHz, kMaxRateHz);
constexpr cfg::Range kLatency = closed(0.0, kMaxLatencyMs);
constexpr cfg::Range kNoise = closed(0.0, kMaxNoise);
constexpr cfg::Range kScript = closed(-kMaxScriptS, kMaxScriptS);
constexpr std::array<std::string_view, 4> kSensorNames{"dvl", "position", "depth", "ahrs"};

// One table per section; every key is required (Presence::kAll).
constexpr std::array<F, 1> kClock{F::number("tick_ms", "", closed(kMinTickMs, kMaxTickMs),
                                            [](auto& c) { return one(c.tick_ms); })};
constexpr std::array<F, 6> kDvl{
    F::number("rate_hz", "", kRate, [](auto& c) { return one(c.dvl.rate_hz); }),
    F::number("latency_ms", "", kLatency, [](auto& c) { return one(c.dvl.latency_ms); }),
    F::number("noise_m_s", "", kNoise, [](auto& c) { return one(c.dvl_noise_m_s); }),
    F::number("ping_ms", "", kLatency, [](auto& c) { return one(c.dvl_ping_ms); }),
    F::number("dropout_start_s", "", kScript, [](auto& c) { return one(c.dvl_dropout_start_s); }),
    F::number("dropout_end_s", "", kScript, [](auto& c) { return one(c.dvl_dropout_end_s); }),
};
constexpr std::array<F, 4> kPosition{
    // 0: the vehicle has no position system (dead reckoning only); else as every sensor's.
    F::number("rate_hz", "", closed(0.0, kMaxRateHz),
              [](auto& c) { return one(c.position.rate_hz); }),
    F::number("latency_ms", "", kLatency, [](auto& c) { return one(c.position.latency_ms); }),
    F::number("noise_m", "", kNoise, [](auto& c) { return one(c.position_noise_m); }),
    F::flag("drops_with_dvl", [](NodeConfig& c) -> bool& { return c.position_drops_with_dvl; }),
};
constexpr std::array<F, 3> kDepth{
    F::number("rate_hz", "", kRate, [](auto& c) { return one(c.depth.rate_hz); }),
    F::number("latency_ms", "", kLatency, [](auto& c) { return one(c.depth.latency_ms); }),
    F::number("noise_m", "", kNoise, [](auto& c) { return one(c.depth_noise_m); }),
};
constexpr std::array<F, 10> kAhrs{
    F::number("rate_hz", "", kRate, [](auto& c) { return one(c.ahrs.rate_hz); }),
    F::number("latency_ms", "", kLatency, [](auto& c) { return one(c.ahrs.latency_ms); }),
    F::number("heading_noise_rad", "", kNoise, [](auto& c) { return one(c.heading_noise_rad); }),
    F::number("yaw_rate_noise_rad_s", "", kNoise,
              [](auto& c) { return one(c.yaw_rate_noise_rad_s); }),
    F::number("yaw_rate_bias_rad_s", "", kNoise,
              [](auto& c) { return one(c.yaw_rate_bias_rad_s); }),
    F::number("yaw_rate_bias_walk_rad_s_rt_s", "", kNoise,
              [](auto& c) { return one(c.yaw_rate_bias_walk_rad_s_rt_s); }),
    F::flag("accel", [](NodeConfig& c) -> bool& { return c.accel_enabled; }),
    F::number("accel_noise_m_s2", "", kNoise, [](auto& c) { return one(c.accel_noise_m_s2); }),
    F::number("accel_bias_m_s2", "", kNoise, [](auto& c) { return one(c.accel_bias_m_s2); }),
    F::number("accel_bias_walk_m_s2_rt_s", "", kNoise,
              [](auto& c) { return one(c.accel_bias_walk_m_s2_rt_s); }),
};
constexpr std::array<F, 3> kThrusters{
    F::number("time_constant_s", "", open_lo(0.0, 10.0),
              [](auto& c) { return one(c.thruster_time_constant_s); }),
    F::number("esc_setpoint_timeout_ms", "", closed(1.0, kMaxTimeoutMs),
              [](auto& c) { return one(c.esc_setpoint_timeout_ms); }),
    F::number("telemetry_period_ms", "", closed(1.0, kMaxTimeoutMs),
              [](auto& c) { return one(c.thruster_telemetry_period_ms); }),
};
constexpr std::array<F, 3> kHeartbeat{
    F::number("period_ms", "", closed(10.0, 60000.0),
              [](auto& c) { return one(c.heartbeat_period_ms); }),
    F::number("stop_at_s", "", kScript, [](auto& c) { return one(c.heartbeat_stop_s); }),
    F::flag("topside", [](NodeConfig& c) -> bool& { return c.topside_heartbeat; }),
};
constexpr std::array<F, 3> kTopside{
    F::number("arm_at_s", "", kScript, [](auto& c) { return one(c.arm_at_s); }),
    F::number("start_trajectory_at_s", "", kScript,
              [](auto& c) { return one(c.start_trajectory_at_s); }),
    // A 128-bit key as 32 hex digits, or "" (none); never echoed.
    F::custom(
        "mac_key", "\"\" or 32 hex digits (a 128-bit key)",
        [](const toml::node& n, NodeConfig& c) -> std::string {
          const std::optional<std::string> s = n.value_exact<std::string>();
          if (!s) {
            return "must be a string";
          }
          c.authenticated = !s->empty();
          if (c.authenticated) {
            const std::optional<proto::auth::Key> k = proto::auth::parse_key_hex(*s);
            if (!k) {
              return "must be \"\" or 32 hex digits (a 128-bit key), got " +
                     std::to_string(s->size()) + " characters";
            }
            c.mac_key = *k;
          }
          return {};
        },
        nullptr),
};
constexpr std::array<F, 1> kNoiseSeed{F::integer(
    "seed", 0, std::numeric_limits<std::int64_t>::max(),
    [](const NodeConfig& c) { return static_cast<std::int64_t>(c.noise_seed); },
    [](NodeConfig& c, std::int64_t v) { c.noise_seed = static_cast<std::uint64_t>(v); })};
constexpr std::array<F, 3> kTime{
    F::flag("follow_time_sync", [](NodeConfig& c) -> bool& { return c.follow_time_sync; }),
    F::name_set("free_running", kSensorNames,
                [](NodeConfig& c) { return std::span<bool>(c.free_running); }),
    F::number("free_running_offset_ms", "", closed(-kMaxOffsetMs, kMaxOffsetMs),
              [](auto& c) { return one(c.free_running_offset_ms); }),
};

/// "node config: dvl.rate_hz must be ...", "node config: [clock] is missing or not a table".
std::string node_message(const cfg::Issue& i) {
  const bool section = i.key.find('.') == std::string::npos;
  if (section && i.problem == cfg::Problem::kUnknownKey) {
    return "node config: [" + i.key + "] is not a known section";
  }
  if (section && (i.problem == cfg::Problem::kMissing || i.problem == cfg::Problem::kNotATable)) {
    return "node config: [" + i.key + "] is missing or not a table";
  }
  return "node config: " + i.key + " " + i.what;
}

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
  toml::table root;
  if (!cfg::parse_document(text, root, error)) {
    error = "node config: " + error;
    return false;
  }
  NodeConfig c;
  cfg::Reader r(root, cfg::Presence::kAll, node_message);
  r.only("", {"clock", "dvl", "position", "depth", "ahrs", "thrusters", "heartbeat", "topside",
              "noise", "time"});
  r.read("clock", c, {kClock});
  r.read("dvl", c, {kDvl});
  r.read("position", c, {kPosition});
  r.read("depth", c, {kDepth});
  r.read("ahrs", c, {kAhrs});
  r.read("thrusters", c, {kThrusters});
  r.read("heartbeat", c, {kHeartbeat});
  r.read("topside", c, {kTopside});
  r.read("noise", c, {kNoiseSeed});
  r.read("time", c, {kTime});
  error = r.error();
  if (error.empty() && c.position.rate_hz > 0.0 && c.position.rate_hz < kMinRateHz) {
    error = "node config: position.rate_hz must be 0 (no position fix) or in [" + fmt(kMinRateHz) +
            ", " + fmt(kMaxRateHz) + "], got " + fmt(c.position.rate_hz);
  }
  check_period(c.dvl, c.tick_ms, "dvl", error);
  if (c.position.rate_hz > 0.0) {
    check_period(c.position, c.tick_ms, "position", error);
  }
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
