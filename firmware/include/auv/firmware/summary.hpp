// Human-readable end-of-run summary of a FirmwareLoop and the receive IDs auv-fw listens to.
// Start-up / shut-down only (stdio, allocation).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "auv/firmware/firmware_loop.hpp"
#include "auv/firmware/realtime.hpp"
#include "auv/hal/candump_log.hpp"

namespace auv::firmware {

/// CAN IDs the firmware consumes (kernel receive filter): Sync, Command, the four sensor
/// messages, and the simulator and topside heartbeats.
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

void print_summary(std::FILE* out, const FirmwareLoop& loop, const TimingStats& timing,
                   const DurationHistogram* compute = nullptr);

/// The frame log's line: frames written, dropped by a full ring, write errors, e.g.
///   log_frames: written 20512 dropped 0 write_errors 0
/// Call after the log thread stopped.
void print_log_summary(std::FILE* out, const hal::FrameLog& log, const hal::CandumpWriter& writer);

}  // namespace auv::firmware
