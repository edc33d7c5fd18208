#include "auv/firmware/core/config.hpp"

#include <toml++/toml.h>

#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <sstream>

#include "auv/config/config_schema.hpp"
#include "auv/firmware/estimation/fusion_horizon.hpp"
#include "auv/hal/text_file.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/vehicle/controller_schema.hpp"
#include "auv/vehicle/description_toml.hpp"

namespace auv::firmware {
namespace {

namespace cfg = auv::config;
using cfg::closed;
using cfg::Need;
using cfg::one;
using cfg::open_lo;

/// A computed figure for a message (a length, a capability): ostream's 6 digits.
std::string fmt_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Bounds of the keys (docs/firmware.md, "Configuration bounds"): what the code can represent
// (every ms -> ns conversion stays far inside int64, every square of a sigma stays finite) and
// what a hovering AUV can do, with a wide margin. The controller's, the vehicle's and the
// trajectory's are shared with scenario files (auv/vehicle/controller_schema.hpp).
constexpr double kMaxTimeoutMs = 600000.0;  ///< 10 min, as [sensors] and [heartbeat]
constexpr double kMaxForceN = vehicle::kMaxForceN;
constexpr double kMaxGain = 1.0e6;   ///< failsafe PD gains
constexpr double kMaxNoise = 1.0e3;  ///< filter sigmas and thresholds (SI units)
constexpr cfg::Range kTimeout = closed(1.0, kMaxTimeoutMs);
constexpr cfg::Range kNoise = closed(0.0, kMaxNoise);
constexpr cfg::Range kSigma = open_lo(0.0, kMaxNoise);

// Every key of every section is required (Presence::kAll): the file is the whole configuration.

using LF = cfg::Field<LoopConfig>;
constexpr std::array<LF, 1> kLoop{
    LF::number("period_ms", "", closed(1.0, 1000.0), [](auto& c) { return one(c.period_ms); })};

using CanF = cfg::Field<CanConfig>;
constexpr std::array<CanF, 1> kCan{CanF::custom(
    "interface", "\"virtual\" or a SocketCAN interface name",
    [](const toml::node& n, CanConfig& c) -> std::string {
      const std::optional<std::string> s = n.value_exact<std::string>();
      if (!s) {
        return "must be a string";
      }
      if (s->empty() || s->size() >= 16) {
        return "must be \"virtual\" or an interface name of 1-15 characters, got " +
               cfg::toml_string(cfg::printable(*s));
      }
      c.interface = *s;
      return {};
    },
    nullptr)};

using RtF = cfg::Field<RealtimeConfig>;
constexpr std::array<RtF, 3> kRealtime{
    RtF::flag("lock_memory", [](RealtimeConfig& c) -> bool& { return c.lock_memory; }),
    RtF::integer(
        "sched_fifo_priority", 0, 99,
        [](const RealtimeConfig& c) -> std::int64_t { return c.sched_fifo_priority; },
        [](RealtimeConfig& c, std::int64_t v) { c.sched_fifo_priority = static_cast<int>(v); }),
    RtF::integer(
        "cpu", -1, 1023, [](const RealtimeConfig& c) -> std::int64_t { return c.cpu; },
        [](RealtimeConfig& c, std::int64_t v) { c.cpu = static_cast<int>(v); }),
};

using HbF = cfg::Field<HeartbeatConfig>;
constexpr std::array<HbF, 5> kHeartbeat{
    HbF::number("period_ms", "", closed(10.0, 60000.0), [](auto& c) { return one(c.period_ms); }),
    HbF::number("topside_timeout_ms", "", kTimeout,
                [](auto& c) { return one(c.topside_timeout_ms); }),
    HbF::flag("require_topside", [](HeartbeatConfig& c) -> bool& { return c.require_topside; }),
    HbF::number("simulator_timeout_ms", "", kTimeout,
                [](auto& c) { return one(c.simulator_timeout_ms); }),
    HbF::flag("require_simulator", [](HeartbeatConfig& c) -> bool& { return c.require_simulator; }),
};

using PlF = cfg::Field<PlausibilityConfig>;
constexpr std::array<PlF, 16> kPlausibility{
    PlF::number("depth_min_m", "", closed(-100.0, 100.0),
                [](auto& c) { return one(c.depth_min_m); }),
    PlF::number("depth_max_m", "", closed(0.0, 11000.0),
                [](auto& c) { return one(c.depth_max_m); }),
    PlF::number("depth_rate_max_m_s", "", closed(1e-3, 100.0),
                [](auto& c) { return one(c.depth_rate_max_m_s); }),
    PlF::number("depth_margin_m", "", closed(0.0, 100.0),
                [](auto& c) { return one(c.depth_margin_m); }),
    PlF::number("speed_max_m_s", "", closed(1e-3, 50.0),
                [](auto& c) { return one(c.speed_max_m_s); }),
    PlF::number("accel_max_m_s2", "", closed(1e-3, 200.0),
                [](auto& c) { return one(c.accel_max_m_s2); }),
    PlF::number("velocity_margin_m_s", "", closed(0.0, 50.0),
                [](auto& c) { return one(c.velocity_margin_m_s); }),
    PlF::number("jerk_max_m_s3", "", closed(1.0, 1e5),
                [](auto& c) { return one(c.jerk_max_m_s3); }),
    PlF::number("accel_margin_m_s2", "", closed(0.0, 200.0),
                [](auto& c) { return one(c.accel_margin_m_s2); }),
    PlF::number("yaw_accel_max_rad_s2", "", closed(1e-3, 1e4),
                [](auto& c) { return one(c.yaw_accel_max_rad_s2); }),
    PlF::number("yaw_rate_margin_rad_s", "", closed(0.0, 20.0),
                [](auto& c) { return one(c.yaw_rate_margin_rad_s); }),
    PlF::number("yaw_rate_max_rad_s", "", closed(1e-3, 20.0),
                [](auto& c) { return one(c.yaw_rate_max_rad_s); }),
    PlF::number("heading_margin_rad", "", closed(0.0, 7.0),
                [](auto& c) { return one(c.heading_margin_rad); }),
    PlF::number("position_max_m", "", closed(1.0, 1e7),
                [](auto& c) { return one(c.position_max_m); }),
    PlF::number("position_margin_m", "", closed(0.0, 1e4),
                [](auto& c) { return one(c.position_margin_m); }),
    PlF::integer(
        "confirm_samples", 1, 10,
        [](const PlausibilityConfig& c) -> std::int64_t { return c.confirm_samples; },
        [](PlausibilityConfig& c, std::int64_t v) {
          c.confirm_samples = static_cast<std::uint32_t>(v);
        }),
};

constexpr std::array<std::string_view, kSensorCount> kSensorNames{"dvl", "position", "depth",
                                                                  "ahrs"};
constexpr std::array<std::string_view, 3> kPolicyNames{"filter", "hold", "model"};
using SeF = cfg::Field<FrontEndConfig>;
constexpr std::array<SeF, 6> kSensors{
    SeF::name(
        "velocity_policy", kPolicyNames,
        [](const FrontEndConfig& c) { return to_string(c.velocity_policy); },
        [](FrontEndConfig& c, std::string_view s) {
          return parse_velocity_policy(s, c.velocity_policy);
        }),
    SeF::number("dvl_timeout_ms", "", kTimeout, [](auto& c) { return one(c.timeout_ms[0]); }),
    SeF::number("position_timeout_ms", "", kTimeout, [](auto& c) { return one(c.timeout_ms[1]); }),
    SeF::number("depth_timeout_ms", "", kTimeout, [](auto& c) { return one(c.timeout_ms[2]); }),
    SeF::number("ahrs_timeout_ms", "", kTimeout, [](auto& c) { return one(c.timeout_ms[3]); }),
    SeF::name_set("required", kSensorNames,
                  [](FrontEndConfig& c) { return std::span<bool>(c.required); }),
};

constexpr std::array<std::string_view, 2> kActionNames{"zero_thrust", "hold_depth"};
constexpr std::array<std::string_view, 4> kUncertaintyNames{"none", "hold", "slow", "surface"};
using FsF = cfg::Field<FailsafeConfig>;
constexpr std::array<FsF, 9> kFailsafe{
    FsF::name(
        "action", kActionNames, [](const FailsafeConfig& c) { return to_string(c.action); },
        [](FailsafeConfig& c, std::string_view s) { return parse_failsafe_action(s, c.action); }),
    FsF::number("hold_depth_kp_n_per_m", "", closed(0.0, kMaxGain),
                [](auto& c) { return one(c.hold_depth_kp_n_per_m); }),
    FsF::number("hold_depth_kd_n_s_per_m", "", closed(0.0, kMaxGain),
                [](auto& c) { return one(c.hold_depth_kd_n_s_per_m); }),
    FsF::number("hold_depth_max_force_n", "", open_lo(0.0, kMaxForceN),
                [](auto& c) { return one(c.hold_depth_max_force_n); }),
    FsF::name(
        "uncertainty_policy", kUncertaintyNames,
        [](const FailsafeConfig& c) { return to_string(c.uncertainty_policy); },
        [](FailsafeConfig& c, std::string_view s) {
          return parse_uncertainty_policy(s, c.uncertainty_policy);
        }),
    FsF::number("uncertainty_bound_m", "", open_lo(0.0, 1e4),
                [](auto& c) { return one(c.uncertainty_bound_m); }),
    FsF::number("uncertainty_persist_ms", "", closed(0.0, 60000.0),
                [](auto& c) { return one(c.uncertainty_persist_ms); }),
    FsF::number("slow_factor", "", open_lo(0.0, 1.0), [](auto& c) { return one(c.slow_factor); }),
    FsF::number("start_max_distance_m", "", open_lo(0.0, 1e4),
                [](auto& c) { return one(c.start_max_distance_m); }),
};

using TiF = cfg::Field<TimeConfig>;
// At most 100 TimeSyncs per second; followers pair TimeSyncs at most 1.5 s apart.
constexpr std::array<TiF, 1> kTime{TiF::number("sync_period_ms", "", closed(10.0, kMaxSyncPeriodMs),
                                               [](auto& c) { return one(c.sync_period_ms); })};
constexpr std::array<std::string_view, 2> kStampNames{"sensor", "receive"};
using StF = cfg::Field<SensorStampConfig>;
constexpr std::array<StF, 4> kStamp{
    StF::name(
        "stamp", kStampNames, [](const SensorStampConfig& c) { return to_string(c.source); },
        [](SensorStampConfig& c, std::string_view s) { return parse_stamp_source(s, c.source); }),
    StF::number("receive_latency_ms", "", closed(0.0, 10000.0),
                [](auto& c) { return one(c.receive_latency_ms); }),
    // The sample's worst age on arrival (fusion_horizon.hpp).
    StF::number("max_latency_ms", "", closed(0.0, 10000.0),
                [](auto& c) { return one(c.max_latency_ms); }),
    StF::number("window_ms", "", closed(0.0, 10000.0), [](auto& c) { return one(c.window_ms); }),
};

using NvF = cfg::Field<NavFilterConfig>;
constexpr std::array<NvF, 30> kNavigation{
    // A number of ms, or "auto": derived from [time.<sensor>] (fusion_horizon.hpp).
    NvF::custom(
        "fusion_delay_ms", "a number of ms in [1, 2000] or \"auto\"",
        [](const toml::node& n, NavFilterConfig& c) -> std::string {
          if (const std::optional<std::string> s = n.value_exact<std::string>()) {
            if (*s != "auto") {
              return "must be a number in [1, " + cfg::format_number(kMaxFusionDelayMs) +
                     "] or \"auto\", got " + cfg::toml_string(cfg::printable(*s));
            }
            c.fusion_delay_auto = true;
            return {};
          }
          double v = 0.0;
          std::string index;
          std::string what;
          bool type_error = false;
          if (!cfg::detail::read_numbers(n, std::span<double>(&v, 1), true, false,
                                         closed(1.0, kMaxFusionDelayMs), "", index, what,
                                         type_error)) {
            return type_error ? "must be a number in [1, " + cfg::format_number(kMaxFusionDelayMs) +
                                    "] or \"auto\""
                              : what;
          }
          c.fusion_delay_ms = v;
          c.fusion_delay_auto = false;
          return {};
        },
        [](const NavFilterConfig& c) -> std::string {
          return c.fusion_delay_auto ? "\"auto\"" : cfg::format_toml_float(c.fusion_delay_ms);
        }),
    NvF::number("imu_max_rate_hz", "", closed(1.0, 2000.0),
                [](auto& c) { return one(c.imu_max_rate_hz); }),
    NvF::number("imu_timeout_ms", "", kTimeout, [](auto& c) { return one(c.imu_timeout_ms); }),
    NvF::number("heading_fusion_period_ms", "", closed(0.0, kMaxTimeoutMs),
                [](auto& c) { return one(c.heading_fusion_period_ms); }),
    NvF::number("accel_noise_m_s2_rt_hz", "", kNoise,
                [](auto& c) { return one(c.accel_noise_m_s2_rt_hz); }),
    NvF::number("accel_missing_noise_m_s2_rt_hz", "", kNoise,
                [](auto& c) { return one(c.accel_missing_noise_m_s2_rt_hz); }),
    NvF::number("accel_bias_noise_m_s3_rt_hz", "", kNoise,
                [](auto& c) { return one(c.accel_bias_noise_m_s3_rt_hz); }),
    NvF::number("gyro_noise_rad_s_rt_hz", "", kNoise,
                [](auto& c) { return one(c.gyro_noise_rad_s_rt_hz); }),
    NvF::number("gyro_bias_noise_rad_s2_rt_hz", "", kNoise,
                [](auto& c) { return one(c.gyro_bias_noise_rad_s2_rt_hz); }),
    NvF::number("position_noise_m_rt_s", "", kNoise,
                [](auto& c) { return one(c.position_noise_m_rt_s); }),
    NvF::number("dvl_noise_m_s", "", kSigma, [](auto& c) { return one(c.dvl_noise_m_s); }),
    NvF::number("position_noise_m", "", kSigma, [](auto& c) { return one(c.position_noise_m); }),
    NvF::number("depth_noise_m", "", kSigma, [](auto& c) { return one(c.depth_noise_m); }),
    NvF::number("heading_noise_rad", "", kSigma, [](auto& c) { return one(c.heading_noise_rad); }),
    NvF::array(
        "gate_nis", "", open_lo(0.0, 1e6), [](auto& c) { return std::span<double>(c.gate_nis); },
        false),
    NvF::number("gate_reset_ms", "", kTimeout, [](auto& c) { return one(c.gate_reset_ms); }),
    NvF::number("gate_gross_factor", "", closed(0.0, 1e6),
                [](auto& c) { return one(c.gate_gross_factor); }),
    NvF::number("drift_slack", "", closed(0.0, 10.0), [](auto& c) { return one(c.drift_slack); }),
    NvF::number("drift_alarm", "", closed(0.0, 1e4), [](auto& c) { return one(c.drift_alarm); }),
    NvF::number("init_position_m", "", kSigma, [](auto& c) { return one(c.init_position_m); }),
    NvF::number("init_velocity_m_s", "", kSigma, [](auto& c) { return one(c.init_velocity_m_s); }),
    NvF::number("init_accel_bias_m_s2", "", kSigma,
                [](auto& c) { return one(c.init_accel_bias_m_s2); }),
    NvF::number("init_gyro_bias_rad_s", "", kSigma,
                [](auto& c) { return one(c.init_gyro_bias_rad_s); }),
    NvF::number("position_degraded_m", "", kSigma,
                [](auto& c) { return one(c.position_degraded_m); }),
    NvF::number("position_stale_m", "", kSigma, [](auto& c) { return one(c.position_stale_m); }),
    NvF::number("velocity_degraded_m_s", "", kSigma,
                [](auto& c) { return one(c.velocity_degraded_m_s); }),
    NvF::number("velocity_stale_m_s", "", kSigma,
                [](auto& c) { return one(c.velocity_stale_m_s); }),
    NvF::number("dvl_aid_timeout_ms", "", kTimeout,
                [](auto& c) { return one(c.dvl_aid_timeout_ms); }),
    NvF::number("position_aid_timeout_ms", "", kTimeout,
                [](auto& c) { return one(c.position_aid_timeout_ms); }),
    NvF::number("fix_blend_time_s", "", closed(0.0, 600.0),
                [](auto& c) { return one(c.fix_blend_time_s); }),
};

// [allocation]: the saturation strategy (AllocationConfig) and the thruster model.
constexpr std::array<std::string_view, 3> kSaturationNames{"scale", "clip", "group_scale"};
constexpr std::array<SaturationStrategy, 3> kSaturationValues{
    SaturationStrategy::kScale, SaturationStrategy::kClip, SaturationStrategy::kGroupScale};
using AlF = cfg::Field<FirmwareConfig>;
constexpr std::array<AlF, 15> kAllocation{
    AlF::flag("lag_compensation",
              [](FirmwareConfig& c) -> bool& { return c.thruster_model.lag_compensation; }),
    AlF::number("thruster_time_constant_s", "", closed(0.0, 10.0),
                [](auto& c) { return one(c.thruster_model.time_constant_s); }),
    AlF::number("thruster_time_constant_min_s", "", closed(0.002, 10.0),
                [](auto& c) { return one(c.thruster_model.time_constant_min_s); }),
    AlF::number("thruster_time_constant_max_s", "", closed(0.002, 10.0),
                [](auto& c) { return one(c.thruster_model.time_constant_max_s); }),
    AlF::flag("lag_identification",
              [](FirmwareConfig& c) -> bool& { return c.thruster_model.identify; }),
    AlF::flag(
        "lag_id_from_acceleration",
        [](FirmwareConfig& c) -> bool& { return c.thruster_model.identify_from_acceleration; }),
    AlF::number("lag_id_memory_s", "", closed(0.5, 3600.0),
                [](auto& c) { return one(c.thruster_model.id_memory_s); }),
    AlF::number("lag_id_noise_n", "", closed(0.01, 1000.0),
                [](auto& c) { return one(c.thruster_model.id_noise_n); }),
    AlF::number("lag_id_min_samples", "", closed(1.0, 1e6),
                [](auto& c) { return one(c.thruster_model.id_min_samples); }),
    AlF::number("lag_id_max_spread", "", closed(1.01, 1000.0),
                [](auto& c) { return one(c.thruster_model.id_max_spread); }),
    AlF::number("lead_pole_bound", "", closed(0.05, 0.99),
                [](auto& c) { return one(c.thruster_model.lead_pole_bound); }),
    AlF::number("telemetry_gate_fraction", "", closed(0.01, 10.0),
                [](auto& c) { return one(c.thruster_model.telemetry_gate_fraction); }),
    AlF::number("telemetry_timeout_ms", "", closed(1.0, 60000.0),
                [](auto& c) { return one(c.thruster_model.telemetry_timeout_ms); }),
    AlF::flag("use_telemetry",
              [](FirmwareConfig& c) -> bool& { return c.thruster_model.use_telemetry; }),
    AlF::name(
        "saturation", kSaturationNames,
        [](const FirmwareConfig& c) {
          for (std::size_t i = 0; i < kSaturationValues.size(); ++i) {
            if (c.allocation.saturation == kSaturationValues[i]) {
              return kSaturationNames[i];
            }
          }
          return kSaturationNames[0];
        },
        [](FirmwareConfig& c, std::string_view s) {
          for (std::size_t i = 0; i < kSaturationNames.size(); ++i) {
            if (s == kSaturationNames[i]) {
              c.allocation.saturation = kSaturationValues[i];
              return true;
            }
          }
          return false;
        }),
};

// [authority] (command_authority.hpp; docs/protocol.md, "Command authority").
using AuF = cfg::Field<AuthorityConfig>;
constexpr std::array<AuF, 4> kAuthority{
    // 0 = seed from the OS.
    AuF::integer(
        "nonce_seed", 0, std::numeric_limits<std::int64_t>::max(),
        [](const AuthorityConfig& c) { return static_cast<std::int64_t>(c.nonce_seed); },
        [](AuthorityConfig& c, std::int64_t v) { c.nonce_seed = static_cast<std::uint64_t>(v); }),
    // The confirm's deadline travels in CommandReply.validity (16 bits of ms).
    AuF::number("challenge_validity_ms", "", closed(50.0, 60000.0),
                [](auto& c) { return one(c.challenge_validity_ms); }),
    // The freshness signal carries 12 bits of ms: the receiver rebuilds it within +-2048 ms.
    AuF::number("freshness_window_ms", "", closed(1.0, 2000.0),
                [](auto& c) { return one(c.freshness_window_ms); }),
    // The key is never echoed: the message gives its length only.
    AuF::custom(
        "mac_key", "\"\" (plain mode) or 32 hex digits (a 128-bit key)",
        [](const toml::node& n, AuthorityConfig& c) -> std::string {
          const std::optional<std::string> key = n.value_exact<std::string>();
          if (!key) {
            return "must be a string";
          }
          c.authenticated = !key->empty();
          if (c.authenticated) {
            const std::optional<proto::auth::Key> k = proto::auth::parse_key_hex(*key);
            if (!k) {
              return "must be \"\" (plain mode) or 32 hex digits (a 128-bit key), got " +
                     std::to_string(key->size()) + " characters";
            }
            c.key = *k;
          }
          return {};
        },
        nullptr),
};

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
void check_plausibility_against_vehicle(cfg::Reader& root, const FirmwareConfig& fw) {
  const VehicleCapability c = vehicle_capability(fw.controller.model, fw.allocation);
  const PlausibilityConfig& p = fw.sensors.plausibility;
  const auto refuse = [&](const char* key, double value, double can, const char* what) {
    root.fail("plausibility." + std::string(key),
              "= " + fmt_number(value) + " is below what the vehicle can do with its thrusters (" +
                  what + " " + fmt_number(can) + "): real motion would be refused");
  };
  // Beyond a sensor's signal range a reading is clipped (and refused as such), so the envelope
  // needs to reach only as far as the sensor can report.
  namespace tables = proto::tables;
  const double speed = std::min(std::max({c.terminal[0], c.terminal[1], c.terminal[2]}),
                                tables::kDvlVelocity[tables::DvlVelocitySignal::kU].max);
  const double accel = std::min(std::max({c.accel[0], c.accel[1], c.accel[2]}),
                                tables::kAhrsMotion[tables::AhrsMotionSignal::kAccelX].max);
  const double yaw_rate = std::min(c.terminal[3], tables::kAhrs[tables::AhrsSignal::kYawRate].max);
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
  } else if (const double tau_s = fw.thruster_model.time_constant_min_s;
             tau_s > 0.0 && p.jerk_max_m_s3 < 2.0 * accel / tau_s) {
    // Full thrust reversed through the fastest lag the thruster model admits.
    refuse("jerk_max_m_s3", p.jerk_max_m_s3, 2.0 * accel / tau_s,
           "twice the acceleration over the shortest thruster time constant, m/s^3");
  } else if (p.yaw_accel_max_rad_s2 < c.accel[3]) {
    refuse("yaw_accel_max_rad_s2", p.yaw_accel_max_rad_s2, c.accel[3],
           "full yaw torque over the yaw inertia, rad/s^2");
  }
}

}  // namespace

bool parse_config(std::string_view toml_text, FirmwareConfig& out, std::string& error) {
  error.clear();
  toml::table root;
  if (!vehicle::parse_config_file_text(toml_text, root, error)) {
    return false;
  }
  FirmwareConfig c;
  cfg::Reader r(root, cfg::Presence::kAll, vehicle::config_file_issue);
  r.only("", {"loop", "can", "realtime", "heartbeat", "sensors", "plausibility", "navigation",
              "failsafe", "time", "vehicle", "controller", "trajectory", "allocation", "thrusters",
              "authority"});
  r.read("loop", c.loop, {kLoop});
  r.read("can", c.can, {kCan});
  r.read("realtime", c.realtime, {kRealtime});
  r.read("heartbeat", c.heartbeat, {kHeartbeat});
  r.read("sensors", c.sensors, {kSensors});
  PlausibilityConfig& p = c.sensors.plausibility;
  r.read("plausibility", p, {kPlausibility});
  if (r.ok() && !(p.depth_max_m > p.depth_min_m)) {
    r.fail("plausibility.depth_max_m", "must be > depth_min_m");
  }
  r.read("navigation", c.sensors.nav, {kNavigation});
  r.read("failsafe", c.failsafe, {kFailsafe});
  r.read("time", c.time, {kTime}, {"dvl", "position", "depth", "ahrs"});
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    r.read("time." + std::string(kSensorNames[i]), c.time.stamp[i], {kStamp});
  }
  vehicle::read_vehicle(r, c.controller.model);
  vehicle::read_controller(r, "controller", c.controller, true);
  vehicle::read_trajectory(r, "trajectory", c.trajectory);
  r.read("allocation", c, {kAllocation});
  if (const ThrusterModelConfig& tm = c.thruster_model;
      r.ok() && !(tm.time_constant_max_s > tm.time_constant_min_s)) {
    r.fail("allocation.thruster_time_constant_max_s", "must be > thruster_time_constant_min_s");
  } else if (r.ok() && tm.time_constant_s > 0.0 &&
             (tm.time_constant_s < tm.time_constant_min_s ||
              tm.time_constant_s > tm.time_constant_max_s)) {
    r.fail("allocation.thruster_time_constant_s",
           "must be 0 or within [thruster_time_constant_min_s, thruster_time_constant_max_s]");
  }
  vehicle::read_thrusters(r, c.allocation, c.thruster_names);
  r.read("authority", c.authority, {kAuthority});
  if (r.ok()) {
    check_plausibility_against_vehicle(r, c);
  }
  if (!r.ok()) {
    error = r.error();
    return false;
  }
  c.controller.dt_s = c.loop.period_ms * 1e-3;
  c.sensors.model = c.controller.model;
  c.sensors.period_s = c.loop.period_ms * 1e-3;
  // The DVL's ping: its samples are window means (NavFilterConfig::dvl_window_ms).
  c.sensors.nav.dvl_window_ms = c.time.stamp[static_cast<std::size_t>(SensorId::kDvl)].window_ms;
  // The fusion horizon: "auto" resolved, checked against the sensors' ages and the rings.
  if (const std::string bad = resolve_fusion_horizon(c.time, c.loop.period_ms, c.sensors);
      !bad.empty()) {
    error = "config: " + bad;
    return false;
  }
  if (const std::string_view bad = nav_config_error(c.sensors.nav, c.sensors.period_s);
      !bad.empty()) {
    error = "config: navigation." + std::string(bad) + " refused (out of range)";
    return false;
  }
  const control::ConfigError ce = control::validate(c.controller);
  if (ce != control::ConfigError::kOk) {
    error =
        "config: controller refused by control::validate: " + std::string(control::to_string(ce)) +
        " (loop.period_ms = " + cfg::format_number(c.loop.period_ms) +
        ", controller.tde_delay_s = " + cfg::format_number(c.controller.tde_delay_s) + ")";
    return false;
  }
  out = std::move(c);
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
