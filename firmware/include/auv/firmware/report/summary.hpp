// Human-readable end-of-run summary of a CanAdapter and the receive IDs auv-fw listens to.
// Start-up / shut-down only (stdio, allocation).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/drivers/realtime.hpp"
#include "auv/hal/candump_log.hpp"

namespace auv::firmware {

/// CAN IDs the firmware receives (kernel receive filter): Sync, Command, the sensor messages,
/// the simulator and topside heartbeats, and its own IDs (only another firmware sends on them).
std::vector<std::uint32_t> firmware_rx_ids();

/// Prints counters, modes and timing, one "key: value" per line. With `compute`, also the
/// compute time's percentiles from its histogram, e.g.
///   compute_percentiles_us: p50 2.5 p99 6.0 max 31.2 over_1ms 0
/// (p50/p99: upper edge of their 0.5 us bin; DurationHistogram).
/// The thruster lag in use per group (time constant, plausible interval, confidence, source, lead
/// gain) and the telemetry counters, one line each ("thruster_lag_heave: ...",
/// "thruster_telemetry: ..."), with a WARNING line when a group runs on its prior. Start-up/end
/// only (allocates).
std::string thruster_lag_summary(const ThrusterModel& m);

/// The time rules' and the bus-node checks' counters (can_adapter.hpp), one line each, with a
/// WARNING line when a time fault, another firmware or a duplicate sender was detected, e.g.
///   time_rules: irregular 0 conflicts 0 unexpected 0 time_faults 0 held_steps 0
///   bus_nodes: own_id_frames 0 foreign_firmware 0 counter_breaks 0 duplicate_senders 0
std::string bus_trust_summary(const CanAdapter& loop);

void print_summary(std::FILE* out, const CanAdapter& loop, const TimingStats& timing,
                   const DurationHistogram* compute = nullptr);

/// The navigation and uncertainty-policy lines of the summary (also printed by `auv-sim can`'s
/// one-process run), e.g.
///   firmware_mode: armed (failsafe causes: none)
///   nav_health_steps: missing 3 ok 0 degraded 2 stale 0 dead_reckoning 795
///   nav_start: without a fix (x, y = 0 at the filter's start: the nav frame's horizontal origin)
///   nav_fixes: fused 0 rejected_gate 0 resets 0
///   nav_position_sigma_m: now 0.0123 max_armed 0.0123
///   uncertainty_policy: hold bound_m 0.100 triggers 0 steps_above 0 first_s none
std::string navigation_summary(const VehicleCore& core);
/// The navigation filter's fusion horizon and what it dropped for age, per sensor, e.g.
///   nav_fusion_horizon: 160 ms (auto: dvl worst age 110 ms + one 50 ms period)
///   nav_dropped_too_old: dvl 0 position 0 depth 0 ahrs 0 ring_full 0
/// (ahrs: heading, yaw-rate and acceleration samples; ring_full: samples the full rings dropped).
std::string fusion_summary_lines(const CanAdapter& loop);
/// One WARNING line per sensor whose samples the filter dropped for age, and one for full rings
/// (empty when nothing was dropped), e.g.
///   WARNING: navigation dropped 57 dvl samples older than its 150 ms fusion horizon on arrival
///   (oldest seen 262.5 ms at the step): ...
std::string fusion_warning_lines(const CanAdapter& loop);

/// The frame log's line: frames written, dropped by a full ring, write errors, e.g.
///   log_frames: written 20512 dropped 0 write_errors 0
/// Call after the log thread stopped.
void print_log_summary(std::FILE* out, const hal::FrameLog& log, const hal::CandumpWriter& writer);

}  // namespace auv::firmware
