// Human-readable end-of-run summary of a FirmwareLoop and the receive IDs auv-fw listens to.
// Start-up / shut-down only (stdio, allocation).
#pragma once

#include <cstdint>
#include <cstdio>
#include <vector>

#include "auv/firmware/firmware_loop.hpp"

namespace auv::firmware {

/// CAN IDs the firmware consumes (kernel receive filter): Sync, Command, the four sensor
/// messages, and the simulator and topside heartbeats.
std::vector<std::uint32_t> firmware_rx_ids();

/// Prints counters, modes and timing, one "key: value" per line.
void print_summary(std::FILE* out, const FirmwareLoop& loop, const TimingStats& timing);

}  // namespace auv::firmware
