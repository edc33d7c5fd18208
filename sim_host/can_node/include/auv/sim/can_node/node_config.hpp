// Configuration of the simulator's CAN node: sensor rates, latencies and noise, thruster and
// ESC behaviour, heartbeats, the scripted topside commands and fault injection. One TOML file per
// scenario (sim_host/can_node/config/*.toml); strict like every config of the project: every field
// required, unknown fields refused, the first bad value stops start-up naming the field.
// Host-only (allocates, parses text).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "auv/protocol/authority.hpp"

namespace auv::sim::can_node {

struct SensorTiming {
  double rate_hz = 0.0;     ///< sampling rate, finite, > 0 and at most the tick rate (position:
                            ///< 0 = no position system, never sampled)
  double latency_ms = 0.0;  ///< sample instant -> frame on the bus (>= 0)
};

struct NodeConfig {
  double tick_ms = 5.0;  ///< internal step of thrusters, plant and sensor sampling

  SensorTiming dvl{4.0, 60.0};
  double dvl_noise_m_s = 0.003;  ///< white noise std on u, v, w
  /// The DVL reports the mean velocity over this window before its sample instant, stamped at
  /// the window's middle (its time of validity); 0 = instantaneous. At most 64 ticks.
  double dvl_ping_ms = 0.0;
  double dvl_dropout_start_s = -1.0;  ///< bottom lock lost in [start, end); < 0 = never
  double dvl_dropout_end_s = -1.0;

  SensorTiming position{4.0, 60.0};  ///< position fix from the DVL's navigation
  double position_noise_m = 0.02;
  /// The fix comes from the DVL's own navigation: invalid (valid = 0) during the DVL dropout.
  bool position_drops_with_dvl = true;

  SensorTiming depth{20.0, 10.0};
  double depth_noise_m = 0.005;

  SensorTiming ahrs{50.0, 5.0};
  double heading_noise_rad = 0.002;
  double yaw_rate_noise_rad_s = 0.001;
  double yaw_rate_bias_rad_s = 0.0;            ///< turn-on bias: std of the value drawn per run
  double yaw_rate_bias_walk_rad_s_rt_s = 0.0;  ///< in-run bias random walk
  /// AhrsMotion: body-frame free acceleration, white noise std per sample and axis.
  double accel_noise_m_s2 = 0.0;
  double accel_bias_m_s2 = 0.0;            ///< turn-on bias: std of the value drawn per axis
  double accel_bias_walk_m_s2_rt_s = 0.0;  ///< in-run bias random walk
  bool accel_enabled = true;               ///< false: an AHRS without AhrsMotion frames

  double thruster_time_constant_s = 0.05;  ///< first-order lag of each thruster (> 0)
  double esc_setpoint_timeout_ms = 200.0;  ///< older setpoints give zero thrust
  double thruster_telemetry_period_ms = 100.0;

  double heartbeat_period_ms = 1000.0;
  double heartbeat_stop_s = -1.0;  ///< fault injection: no simulator heartbeat from then; < 0 never
  bool topside_heartbeat = false;  ///< also send the topside's heartbeat (node 2)

  double arm_at_s = 0.5;               ///< scripted topside: arm command; < 0 = never
  double start_trajectory_at_s = 1.0;  ///< start-trajectory command (trajectory 0); < 0 = never
  /// Authenticated mode ([topside] mac_key, the key of auv-fw's [authority] mac_key): Commands
  /// carry a MAC and a freshness value, every Sync is followed by its SyncAuth. Off by default.
  bool authenticated = false;
  proto::auth::Key mac_key{};

  std::uint64_t noise_seed = 1;  ///< same seed, same noise: runs are reproducible

  /// Real time on SocketCAN: follow auv-fw's TimeSync and stamp sample_time in firmware time once
  /// synchronized (before: the node's own clock, counted). Lock-step: unused (Sync is the time).
  bool follow_time_sync = true;
  /// Sensors that cannot follow TimeSync, in the order dvl, position, depth, ahrs: their
  /// sample_time is a free-running clock (the node's own clock + free_running_offset_ms), in
  /// lock-step too, so the firmware must stamp them on reception (auv-fw [time] stamp = "receive").
  std::array<bool, 4> free_running{};
  double free_running_offset_ms = 0.0;
};

/// Parses TOML text; false with a one-line message naming the field on any problem.
bool parse_node_config(std::string_view text, NodeConfig& out, std::string& error);
bool load_node_config(const std::string& path, NodeConfig& out, std::string& error);

}  // namespace auv::sim::can_node
