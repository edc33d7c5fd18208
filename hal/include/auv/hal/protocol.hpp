// The AUV wire protocol: message and signal tables (the single C++ source of truth, checked
// against docs/auv.dbc by tests/hal/check_dbc.py), typed messages, and a constexpr,
// allocation-free codec. docs/protocol.md explains the design.
//
// Every frame: classic CAN 2.0, 11-bit ID, DLC 8, Intel (little-endian) signals.
//   byte 0        CRC-8 SAE J1850 over (data ID low byte, data ID high byte, bytes 1..7)
//   byte 1 [3:0]  rolling counter 0..15
//   bits 12..63   payload signals (tables below)
// Data ID (AUTOSAR E2E profile 1 style): kProtocolVersion << 11 | CAN ID, so a frame of another
// protocol version or a frame copied onto another ID fails its CRC.
//
// Real-time safety: everything in this header is constexpr, allocation-free, exception-free and
// O(number of signals). No I/O.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <variant>

#include "auv/hal/can_frame.hpp"
#include "auv/hal/crc8.hpp"

namespace auv::hal::proto {

inline constexpr std::uint8_t kProtocolVersion = 1;
inline constexpr std::uint8_t kFrameLength = 8;
inline constexpr std::uint8_t kCounterModulo = 16;
/// Most payload signals in one message (the codec's fixed scratch capacity).
inline constexpr std::size_t kMaxSignals = 8;
/// Sensor sample times are the low 14 bits of bus time in ms; they wrap every 16.384 s.
inline constexpr std::uint16_t kSampleTimeModulo_ms = 1U << 14U;

// ---------------------------------------------------------------------------------------------
// Tables
// ---------------------------------------------------------------------------------------------

enum class MessageKind : std::uint8_t {
  kSync = 0,
  kTimeSync,
  kCommand,
  kThrusterSetpoints,
  kAhrs,
  kAhrsMotion,
  kPressureDepth,
  kDvlVelocity,
  kPositionFix,
  kThrusterTelemetry,
  kControllerStatus,
  kControllerSigma,
  kControllerError,
  kControllerFaults,
  kLoopTiming,
  kHeartbeat,
  kSyncAuth,
  kCommandReply,
  kCount,
};

/// One signal, exactly as the DBC states it. Byte order is always Intel (DBC "@1"); start_bit is
/// the position of the least significant bit, bit 0 = byte 0 bit 0. physical = raw * factor +
/// offset; a raw value outside [min, max] (converted to raw) is rejected on decode and saturated
/// on encode.
struct SignalSpec {
  std::string_view name;
  std::uint8_t start_bit;
  std::uint8_t length;  ///< bits, 1..32
  bool is_signed;       ///< two's complement raw value
  double factor;
  double offset;
  double min;  ///< physical
  double max;  ///< physical
  std::string_view unit;
  std::string_view comment;
};

/// One CAN ID. Kinds that use several IDs (setpoint groups, per-thruster telemetry, per-node
/// heartbeats) have one spec per ID, told apart by `instance`.
struct MessageSpec {
  std::string_view name;  ///< DBC message name
  MessageKind kind;
  std::uint16_t id;
  std::uint8_t instance;  ///< setpoint group, thruster index or node id; 0 for single-ID kinds
  std::uint16_t cycle_time_ms;          ///< nominal period; 0 for event-driven messages
  std::string_view sender;              ///< DBC node name
  std::span<const SignalSpec> signals;  ///< payload only; the header is kHeaderSignals
  std::string_view comment;
};

/// The E2E header every message starts with (listed in the DBC in every message).
inline constexpr std::array<SignalSpec, 2> kHeaderSignals{{
    {"crc", 0, 8, false, 1.0, 0.0, 0.0, 255.0, "", "CRC-8 SAE J1850 over data ID and bytes 1..7"},
    {"counter", 8, 4, false, 1.0, 0.0, 0.0, 15.0, "", "rolling counter, +1 per frame, wraps"},
}};

namespace tables {
// Sensor messages share their first two payload signals.
constexpr SignalSpec sensor_valid(std::string_view name, std::string_view comment) {
  return {name, 12, 1, false, 1.0, 0.0, 0.0, 1.0, "", comment};
}
inline constexpr SignalSpec kSampleTime{
    "sample_time", 13,  14,      false, 1.0,
    0.0,           0.0, 16383.0, "ms",  "low 14 bits of bus time at sampling"};

inline constexpr std::array<SignalSpec, 2> kSync{{
    {"step_index", 12, 20, false, 1.0, 0.0, 0.0, 1048575.0, "", "lock-step index, modulo 2^20"},
    {"sim_time", 32, 32, false, 1.0, 0.0, 0.0, 4294967295.0, "ms", "bus time of this step"},
}};
// The firmware is the bus's time master (DroneCAN GlobalTimeSync style, two-step): each TimeSync
// carries the firmware's time of the *previous* TimeSync's transmission, so a follower pairs it
// with its own reception stamp of that previous frame. 44-bit us time split in two signals (a
// signal is at most 32 bits); previous_time = previous_time_low + previous_time_high, both in us.
inline constexpr std::array<SignalSpec, 4> kTimeSync{{
    {"previous_valid", 12, 1, false, 1.0, 0.0, 0.0, 1.0, "",
     "1 = previous_time is the firmware time of the previous TimeSync (sequence - 1)"},
    {"sequence", 13, 7, false, 1.0, 0.0, 0.0, 127.0, "", "+1 per TimeSync, modulo 2^7"},
    {"previous_time_low", 20, 32, false, 1.0, 0.0, 0.0, 4294967295.0, "us",
     "firmware time of the previous TimeSync, modulo 2^32 us"},
    {"previous_time_high", 52, 12, false, 4294967296.0, 0.0, 0.0, 17587891077120.0, "us",
     "firmware time of the previous TimeSync, multiples of 2^32 us"},
}};
// Command authority (docs/protocol.md, "Command authority"): arm is a request the firmware answers
// with a CommandReply carrying a nonce; arm_confirm completes it. `auth` is, in plain mode, the
// nonce an arm_confirm echoes (0 otherwise); in authenticated mode, the 24-bit MAC of every
// command (hal/authority.hpp command_mac), with the low 12 bits of the freshness value in
// `freshness` (0 in plain mode).
inline constexpr std::array<SignalSpec, 5> kCommand{{
    {"command", 12, 4, false, 1.0, 0.0, 1.0, 6.0, "",
     "1 arm (request), 2 disarm, 3 select controller, 4 start trajectory, 5 hold, 6 arm confirm"},
    {"controller", 16, 4, false, 1.0, 0.0, 0.0, 3.0, "",
     "for select: 0 full_model, 1 nominal_gsta, 2 gsta_tde, 3 pid"},
    {"trajectory", 20, 8, false, 1.0, 0.0, 0.0, 255.0, "", "for start: trajectory id"},
    {"auth", 28, 24, false, 1.0, 0.0, 0.0, 16777215.0, "",
     "plain mode: arm confirm's nonce, else 0; authenticated mode: 24-bit MAC"},
    {"freshness", 52, 12, false, 1.0, 0.0, 0.0, 4095.0, "ms",
     "authenticated mode: low 12 bits of the freshness value (firmware time, ms); plain: 0"},
}};
inline constexpr std::array<SignalSpec, 4> kSetpoints0{{
    {"armed", 12, 1, false, 1.0, 0.0, 0.0, 1.0, "", "1 = thrusters may run"},
    {"thrust_0", 16, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 0 thrust setpoint"},
    {"thrust_1", 32, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 1 thrust setpoint"},
    {"thrust_2", 48, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 2 thrust setpoint"},
}};
inline constexpr std::array<SignalSpec, 4> kSetpoints1{{
    {"armed", 12, 1, false, 1.0, 0.0, 0.0, 1.0, "", "1 = thrusters may run"},
    {"thrust_3", 16, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 3 thrust setpoint"},
    {"thrust_4", 32, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 4 thrust setpoint"},
    {"thrust_5", 48, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 5 thrust setpoint"},
}};
inline constexpr std::array<SignalSpec, 3> kSetpoints2{{
    {"armed", 12, 1, false, 1.0, 0.0, 0.0, 1.0, "", "1 = thrusters may run"},
    {"thrust_6", 16, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 6 thrust setpoint"},
    {"thrust_7", 32, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "thruster 7 thrust setpoint"},
}};
inline constexpr std::array<SignalSpec, 4> kAhrs{{
    sensor_valid("valid", "1 = measurement valid"),
    kSampleTime,
    {"heading", 27, 16, false, 0.0001, 0.0, 0.0, 6.2831, "rad", "yaw psi, NED, [0, 2 pi)"},
    {"yaw_rate", 43, 16, true, 0.0005, 0.0, -16.0, 16.0, "rad/s", "body yaw rate r"},
}};
// Body-frame linear acceleration with gravity removed (an AHRS's "free acceleration", rotated into
// the body frame): a = R^T d2p/dt2, so du/dt = a_x + r v, dv/dt = a_y - r u, dw/dt = a_z.
inline constexpr std::array<SignalSpec, 5> kAhrsMotion{{
    sensor_valid("valid", "1 = measurement valid"),
    kSampleTime,
    {"accel_x", 27, 12, true, 0.01, 0.0, -20.48, 20.47, "m/s^2",
     "body x acceleration, gravity removed"},
    {"accel_y", 39, 12, true, 0.01, 0.0, -20.48, 20.47, "m/s^2",
     "body y acceleration, gravity removed"},
    {"accel_z", 51, 12, true, 0.01, 0.0, -20.48, 20.47, "m/s^2",
     "body z acceleration (down), gravity removed"},
}};
inline constexpr std::array<SignalSpec, 3> kPressureDepth{{
    sensor_valid("valid", "1 = measurement valid"),
    kSampleTime,
    {"depth", 27, 24, true, 0.001, 0.0, -10.0, 6000.0, "m", "depth z, positive down"},
}};
inline constexpr std::array<SignalSpec, 5> kDvlVelocity{{
    sensor_valid("bottom_lock", "1 = bottom lock, velocity valid"),
    kSampleTime,
    {"u", 27, 12, true, 0.002, 0.0, -4.096, 4.094, "m/s", "body surge velocity"},
    {"v", 39, 12, true, 0.002, 0.0, -4.096, 4.094, "m/s", "body sway velocity"},
    {"w", 51, 12, true, 0.002, 0.0, -4.096, 4.094, "m/s", "body heave velocity, down positive"},
}};
inline constexpr std::array<SignalSpec, 4> kPositionFix{{
    sensor_valid("valid", "1 = measurement valid"),
    kSampleTime,
    {"x", 27, 18, true, 0.01, 0.0, -1310.72, 1310.71, "m", "north of the mission origin"},
    {"y", 45, 18, true, 0.01, 0.0, -1310.72, 1310.71, "m", "east of the mission origin"},
}};
inline constexpr std::array<SignalSpec, 4> kThrusterTelemetry{{
    {"armed", 12, 1, false, 1.0, 0.0, 0.0, 1.0, "", "1 = the ESC is armed"},
    {"thrust", 16, 16, true, 0.1, 0.0, -3000.0, 3000.0, "N", "estimated thrust"},
    {"current", 32, 12, false, 0.01, 0.0, 0.0, 40.95, "A", "motor current"},
    {"faults", 44, 8, false, 1.0, 0.0, 0.0, 255.0, "",
     "bit 0 overcurrent, 1 overtemperature, 2 stall, 3 setpoint timeout"},
}};
inline constexpr std::array<SignalSpec, 5> kControllerStatus{{
    {"mode", 12, 4, false, 1.0, 0.0, 0.0, 4.0, "",
     "0 init, 1 disarmed, 2 armed hold, 3 tracking, 4 failsafe"},
    {"controller", 16, 4, false, 1.0, 0.0, 0.0, 3.0, "",
     "0 full_model, 1 nominal_gsta, 2 gsta_tde, 3 pid"},
    {"trajectory", 20, 8, false, 1.0, 0.0, 0.0, 255.0, "", "active trajectory id"},
    {"step_index", 28, 20, false, 1.0, 0.0, 0.0, 1048575.0, "", "control step, modulo 2^20"},
    {"loop_time", 48, 16, false, 1.0, 0.0, 0.0, 65535.0, "us", "execution time of the step"},
}};
inline constexpr std::array<SignalSpec, 4> kControllerSigma{{
    {"sigma_x", 12, 13, true, 0.001, 0.0, -4.096, 4.095, "m/s", "sliding variable, x"},
    {"sigma_y", 25, 13, true, 0.001, 0.0, -4.096, 4.095, "m/s", "sliding variable, y"},
    {"sigma_z", 38, 13, true, 0.001, 0.0, -4.096, 4.095, "m/s", "sliding variable, z"},
    {"sigma_yaw", 51, 13, true, 0.001, 0.0, -4.096, 4.095, "rad/s", "sliding variable, yaw"},
}};
inline constexpr std::array<SignalSpec, 4> kControllerError{{
    {"error_x", 12, 13, true, 0.001, 0.0, -4.096, 4.095, "m", "tracking error, x"},
    {"error_y", 25, 13, true, 0.001, 0.0, -4.096, 4.095, "m", "tracking error, y"},
    {"error_z", 38, 13, true, 0.001, 0.0, -4.096, 4.095, "m", "tracking error, z"},
    {"error_yaw", 51, 13, true, 0.001, 0.0, -4.096, 4.095, "rad", "tracking error, yaw"},
}};
inline constexpr std::array<SignalSpec, 6> kControllerFaults{{
    {"failsafe_reason", 12, 4, false, 1.0, 0.0, 0.0, 15.0, "", "0 none; firmware-defined codes"},
    {"overrun_count", 16, 16, false, 1.0, 0.0, 0.0, 65535.0, "", "loop overruns, modulo 2^16"},
    {"rx_reject_count", 32, 16, false, 1.0, 0.0, 0.0, 65535.0, "",
     "frames rejected by the codec, modulo 2^16"},
    {"stale_sensor_count", 48, 8, false, 1.0, 0.0, 0.0, 255.0, "",
     "sensor freshness violations, modulo 2^8"},
    {"nonfinite_count", 56, 4, false, 1.0, 0.0, 0.0, 15.0, "",
     "non-finite controller outputs, modulo 2^4"},
    {"saturated_mask", 60, 4, false, 1.0, 0.0, 0.0, 15.0, "", "bit i: axis i force saturated"},
}};
// Cumulative since the real-time loop started; saturated at the top of the range. Overruns are
// in ControllerFaults.overrun_count.
inline constexpr std::array<SignalSpec, 4> kLoopTiming{{
    {"jitter_mean", 12, 10, false, 1.0, 0.0, 0.0, 1023.0, "us",
     "mean |wake-up - deadline| since start, saturated"},
    {"compute_mean", 22, 10, false, 1.0, 0.0, 0.0, 1023.0, "us",
     "mean step compute time since start, saturated"},
    {"jitter_max", 32, 16, false, 1.0, 0.0, 0.0, 65535.0, "us",
     "max |wake-up - deadline| since start, saturated"},
    {"compute_max", 48, 16, false, 1.0, 0.0, 0.0, 65535.0, "us",
     "max step compute time since start, saturated"},
}};
inline constexpr std::array<SignalSpec, 5> kHeartbeat{{
    {"state", 12, 4, false, 1.0, 0.0, 0.0, 4.0, "",
     "0 booting, 1 operational, 2 degraded, 3 fault, 4 stopping"},
    {"uptime", 16, 24, false, 1.0, 0.0, 0.0, 16777215.0, "s", "since node start; drops on restart"},
    {"health", 40, 8, false, 1.0, 0.0, 0.0, 3.0, "", "0 ok, 1 warning, 2 error, 3 critical"},
    {"rx_error_count", 48, 8, false, 1.0, 0.0, 0.0, 255.0, "", "receive errors, saturating"},
    {"tx_error_count", 56, 8, false, 1.0, 0.0, 0.0, 255.0, "", "transmit errors, saturating"},
}};
// Authenticated mode only: follows each Sync, carrying its MAC (a Sync has no room for one).
inline constexpr std::array<SignalSpec, 2> kSyncAuth{{
    {"mac", 12, 24, false, 1.0, 0.0, 0.0, 16777215.0, "",
     "24-bit MAC over the preceding Sync (hal/authority.hpp sync_mac)"},
    {"sim_time_low", 36, 16, false, 1.0, 0.0, 0.0, 65535.0, "ms",
     "low 16 bits of that Sync's sim_time"},
}};
// The firmware's answer to each Command it processed: the outcome and, for an accepted arm
// request, the challenge (nonce, validity) the arm confirm must answer.
inline constexpr std::array<SignalSpec, 5> kCommandReply{{
    {"command", 12, 4, false, 1.0, 0.0, 1.0, 6.0, "", "the command answered (Command.command)"},
    {"outcome", 16, 4, false, 1.0, 0.0, 0.0, 10.0, "",
     "0 accepted, 1 challenge, 2 refused unhealthy, 3 wrong mode, 4 failsafe latched, "
     "5 no challenge, 6 wrong nonce, 7 expired, 8 bad MAC, 9 stale freshness, 10 bad argument"},
    {"causes", 20, 4, false, 1.0, 0.0, 0.0, 15.0, "",
     "active failsafe trigger causes (ControllerFaults.failsafe_reason bits)"},
    {"nonce", 24, 24, false, 1.0, 0.0, 0.0, 16777215.0, "",
     "outcome challenge: the nonce the arm confirm must carry; else 0"},
    {"validity", 48, 16, false, 1.0, 0.0, 0.0, 65535.0, "ms",
     "outcome challenge: the confirm must arrive within this long; else 0"},
}};
}  // namespace tables

/// Node names and ids (heartbeat ID = 0x700 + node id).
enum class NodeId : std::uint8_t {
  kFirmware = 0,
  kSimulator = 1,
  kTopside = 2,
  kDvl = 3,
  kAhrs = 4,
  kPressure = 5,
  kEsc = 6,
};
inline constexpr std::uint8_t kNodeCount = 7;
inline constexpr std::uint8_t kThrusterCount = 8;
inline constexpr std::uint8_t kThrustersPerSetpointFrame = 3;
inline constexpr std::uint8_t kSetpointGroups = 3;  ///< 3 + 3 + 2 thrusters

/// Every message of the protocol, in priority order (lowest ID = highest priority).
inline constexpr std::array<MessageSpec, 33> kMessages{{
    {"Sync", MessageKind::kSync, 0x010, 0, 0, "Simulator", tables::kSync,
     "lock-step tick: the firmware runs one step per Sync"},
    {"TimeSync", MessageKind::kTimeSync, 0x011, 0, 500, "Firmware", tables::kTimeSync,
     "bus time master: firmware time of the previous TimeSync's transmission"},
    {"SyncAuth", MessageKind::kSyncAuth, 0x012, 0, 0, "Simulator", tables::kSyncAuth,
     "authenticated mode: the MAC of the Sync just before"},
    {"Command", MessageKind::kCommand, 0x020, 0, 0, "Topside", tables::kCommand,
     "operator or mission computer command"},
    {"CommandReply", MessageKind::kCommandReply, 0x021, 0, 0, "Firmware", tables::kCommandReply,
     "outcome of a Command; an arm request's challenge"},
    {"ThrusterSetpoints0", MessageKind::kThrusterSetpoints, 0x100, 0, 50, "Firmware",
     tables::kSetpoints0, "thrusters 0..2"},
    {"ThrusterSetpoints1", MessageKind::kThrusterSetpoints, 0x101, 1, 50, "Firmware",
     tables::kSetpoints1, "thrusters 3..5"},
    {"ThrusterSetpoints2", MessageKind::kThrusterSetpoints, 0x102, 2, 50, "Firmware",
     tables::kSetpoints2, "thrusters 6..7"},
    {"Ahrs", MessageKind::kAhrs, 0x200, 0, 10, "Ahrs", tables::kAhrs, "heading and yaw rate"},
    {"AhrsMotion", MessageKind::kAhrsMotion, 0x201, 0, 10, "Ahrs", tables::kAhrsMotion,
     "body-frame linear acceleration, gravity removed, sampled with Ahrs"},
    {"PressureDepth", MessageKind::kPressureDepth, 0x210, 0, 50, "Pressure", tables::kPressureDepth,
     "depth from the pressure sensor"},
    {"DvlVelocity", MessageKind::kDvlVelocity, 0x220, 0, 250, "Dvl", tables::kDvlVelocity,
     "DVL body velocity"},
    {"PositionFix", MessageKind::kPositionFix, 0x230, 0, 250, "Dvl", tables::kPositionFix,
     "horizontal position from DVL dead reckoning / acoustic navigation"},
    {"ThrusterTelemetry0", MessageKind::kThrusterTelemetry, 0x300, 0, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 0"},
    {"ThrusterTelemetry1", MessageKind::kThrusterTelemetry, 0x301, 1, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 1"},
    {"ThrusterTelemetry2", MessageKind::kThrusterTelemetry, 0x302, 2, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 2"},
    {"ThrusterTelemetry3", MessageKind::kThrusterTelemetry, 0x303, 3, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 3"},
    {"ThrusterTelemetry4", MessageKind::kThrusterTelemetry, 0x304, 4, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 4"},
    {"ThrusterTelemetry5", MessageKind::kThrusterTelemetry, 0x305, 5, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 5"},
    {"ThrusterTelemetry6", MessageKind::kThrusterTelemetry, 0x306, 6, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 6"},
    {"ThrusterTelemetry7", MessageKind::kThrusterTelemetry, 0x307, 7, 100, "Esc",
     tables::kThrusterTelemetry, "thruster 7"},
    {"ControllerStatus", MessageKind::kControllerStatus, 0x400, 0, 50, "Firmware",
     tables::kControllerStatus, "mode, active controller, step and loop timing"},
    {"ControllerSigma", MessageKind::kControllerSigma, 0x401, 0, 50, "Firmware",
     tables::kControllerSigma, "sliding variable sigma = de + Gamma e"},
    {"ControllerError", MessageKind::kControllerError, 0x402, 0, 50, "Firmware",
     tables::kControllerError, "tracking error e = zeta1_d - zeta1"},
    {"ControllerFaults", MessageKind::kControllerFaults, 0x403, 0, 50, "Firmware",
     tables::kControllerFaults, "fault counters"},
    {"LoopTiming", MessageKind::kLoopTiming, 0x404, 0, 1000, "Firmware", tables::kLoopTiming,
     "real-time loop wake-up jitter and compute time"},
    {"HeartbeatFirmware", MessageKind::kHeartbeat, 0x700, 0, 1000, "Firmware", tables::kHeartbeat,
     "node 0"},
    {"HeartbeatSimulator", MessageKind::kHeartbeat, 0x701, 1, 1000, "Simulator", tables::kHeartbeat,
     "node 1"},
    {"HeartbeatTopside", MessageKind::kHeartbeat, 0x702, 2, 1000, "Topside", tables::kHeartbeat,
     "node 2"},
    {"HeartbeatDvl", MessageKind::kHeartbeat, 0x703, 3, 1000, "Dvl", tables::kHeartbeat, "node 3"},
    {"HeartbeatAhrs", MessageKind::kHeartbeat, 0x704, 4, 1000, "Ahrs", tables::kHeartbeat,
     "node 4"},
    {"HeartbeatPressure", MessageKind::kHeartbeat, 0x705, 5, 1000, "Pressure", tables::kHeartbeat,
     "node 5"},
    {"HeartbeatEsc", MessageKind::kHeartbeat, 0x706, 6, 1000, "Esc", tables::kHeartbeat, "node 6"},
}};

/// A named raw value of an enumerated signal (DBC VAL_).
struct ValueName {
  std::int64_t raw;
  std::string_view name;
};

/// Value names of one enumerated signal, for every message of `kind` that has it.
struct ValueTable {
  MessageKind kind;
  std::string_view signal;
  std::span<const ValueName> names;
};

namespace tables {
inline constexpr std::array<ValueName, 6> kCommandNames{{{1, "arm"},
                                                         {2, "disarm"},
                                                         {3, "select_controller"},
                                                         {4, "start_trajectory"},
                                                         {5, "hold"},
                                                         {6, "arm_confirm"}}};
inline constexpr std::array<ValueName, 11> kOutcomeNames{{{0, "accepted"},
                                                          {1, "challenge"},
                                                          {2, "refused_unhealthy"},
                                                          {3, "refused_wrong_mode"},
                                                          {4, "refused_failsafe"},
                                                          {5, "no_challenge"},
                                                          {6, "wrong_nonce"},
                                                          {7, "expired"},
                                                          {8, "bad_mac"},
                                                          {9, "stale_freshness"},
                                                          {10, "bad_argument"}}};
inline constexpr std::array<ValueName, 4> kControllerNames{
    {{0, "full_model"}, {1, "nominal_gsta"}, {2, "gsta_tde"}, {3, "pid"}}};
inline constexpr std::array<ValueName, 5> kModeNames{
    {{0, "init"}, {1, "disarmed"}, {2, "armed_hold"}, {3, "tracking"}, {4, "failsafe"}}};
inline constexpr std::array<ValueName, 5> kStateNames{
    {{0, "booting"}, {1, "operational"}, {2, "degraded"}, {3, "fault"}, {4, "stopping"}}};
inline constexpr std::array<ValueName, 4> kHealthNames{
    {{0, "ok"}, {1, "warning"}, {2, "error"}, {3, "critical"}}};
}  // namespace tables

inline constexpr std::array<ValueTable, 8> kValueTables{{
    {MessageKind::kCommand, "command", tables::kCommandNames},
    {MessageKind::kCommandReply, "command", tables::kCommandNames},
    {MessageKind::kCommandReply, "outcome", tables::kOutcomeNames},
    {MessageKind::kCommand, "controller", tables::kControllerNames},
    {MessageKind::kControllerStatus, "mode", tables::kModeNames},
    {MessageKind::kControllerStatus, "controller", tables::kControllerNames},
    {MessageKind::kHeartbeat, "state", tables::kStateNames},
    {MessageKind::kHeartbeat, "health", tables::kHealthNames},
}};

/// The value names of a signal, or an empty span.
constexpr std::span<const ValueName> value_names(MessageKind kind, std::string_view signal) {
  for (const ValueTable& t : kValueTables) {
    if (t.kind == kind && t.signal == signal) {
      return t.names;
    }
  }
  return {};
}

/// E2E data ID of a message.
constexpr std::uint16_t data_id(const MessageSpec& spec) {
  return static_cast<std::uint16_t>((static_cast<unsigned>(kProtocolVersion) << 11U) | spec.id);
}

/// Index into kMessages of a CAN ID, or kNoMessage. (The codec works with indices rather than
/// comparing pointers, which GCC cannot evaluate at compile time under -fsanitize=undefined.)
inline constexpr std::size_t kNoMessage = kMessages.size();
constexpr std::size_t find_index(std::uint32_t id) {
  for (std::size_t i = 0; i < kMessages.size(); ++i) {
    if (kMessages[i].id == id) {
      return i;
    }
  }
  return kNoMessage;
}
/// Index into kMessages of one instance of a kind, or kNoMessage.
constexpr std::size_t find_index(MessageKind kind, std::uint8_t instance) {
  for (std::size_t i = 0; i < kMessages.size(); ++i) {
    if (kMessages[i].kind == kind && kMessages[i].instance == instance) {
      return i;
    }
  }
  return kNoMessage;
}

/// The spec for a CAN ID, or nullptr.
constexpr const MessageSpec* find_spec(std::uint32_t id) {
  const std::size_t i = find_index(id);
  return i == kNoMessage ? nullptr : &kMessages[i];
}

/// The spec of one instance of a kind, or nullptr.
constexpr const MessageSpec* find_spec(MessageKind kind, std::uint8_t instance) {
  const std::size_t i = find_index(kind, instance);
  return i == kNoMessage ? nullptr : &kMessages[i];
}

std::string_view to_string(MessageKind kind);

// ---------------------------------------------------------------------------------------------
// Raw helpers and table validation
// ---------------------------------------------------------------------------------------------

namespace detail {
constexpr std::int64_t round_half_away(double x) {
  return x >= 0.0 ? static_cast<std::int64_t>(x + 0.5) : -static_cast<std::int64_t>(-x + 0.5);
}
constexpr std::int64_t raw_bits_min(const SignalSpec& s) {
  return s.is_signed ? -(std::int64_t{1} << (s.length - 1U)) : 0;
}
constexpr std::int64_t raw_bits_max(const SignalSpec& s) {
  return s.is_signed ? (std::int64_t{1} << (s.length - 1U)) - 1 : (std::int64_t{1} << s.length) - 1;
}
}  // namespace detail

/// Raw limits of a signal's physical [min, max].
constexpr std::int64_t raw_min(const SignalSpec& s) {
  return detail::round_half_away((s.min - s.offset) / s.factor);
}
constexpr std::int64_t raw_max(const SignalSpec& s) {
  return detail::round_half_away((s.max - s.offset) / s.factor);
}

/// True when every table is self-consistent: lengths 1..32, signals inside the 8 bytes and clear
/// of the header and of each other, ranges representable, IDs unique, 11-bit and sorted.
constexpr bool tables_are_consistent() {
  std::uint32_t previous_id = 0;
  bool first = true;
  for (const MessageSpec& m : kMessages) {
    if (m.id > kMaxStandardId || (!first && m.id <= previous_id)) {
      return false;
    }
    if (m.signals.size() > kMaxSignals) {
      return false;
    }
    first = false;
    previous_id = m.id;
    std::uint64_t used = 0xFFFULL;  // crc + counter
    for (const SignalSpec& s : m.signals) {
      if (s.length == 0 || s.length > 32 || s.start_bit + s.length > 64 || !(s.factor > 0.0)) {
        return false;
      }
      const std::uint64_t mask = ((std::uint64_t{1} << s.length) - 1U) << s.start_bit;
      if ((used & mask) != 0) {
        return false;
      }
      used |= mask;
      if (raw_min(s) < detail::raw_bits_min(s) || raw_max(s) > detail::raw_bits_max(s) ||
          raw_min(s) > raw_max(s)) {
        return false;
      }
    }
  }
  return true;
}
static_assert(tables_are_consistent(), "protocol tables overlap, overflow or are unsorted");

/// Age of a measurement in ms, from the bus time now (ms) and the 14-bit sample time it carries.
/// Exact for ages below 16.384 s; a receiver that also checks its own reception time can tell
/// older frames apart.
constexpr std::uint16_t sample_age_ms(std::uint32_t now_ms, std::uint16_t sample_time_ms) {
  return static_cast<std::uint16_t>((now_ms - sample_time_ms) % kSampleTimeModulo_ms);
}

// ---------------------------------------------------------------------------------------------
// Typed messages. Field units are in the names; ranges are those of the tables above.
// ---------------------------------------------------------------------------------------------

enum class CommandCode : std::uint8_t {
  kArm = 1,
  kDisarm = 2,
  kSelectController = 3,
  kStartTrajectory = 4,
  kHold = 5,
  kArmConfirm = 6,  ///< completes an arm request: carries the challenge's nonce (or its MAC)
};
/// CommandReply.outcome.
enum class CommandOutcome : std::uint8_t {
  kAccepted = 0,
  kChallenge = 1,  ///< arm request accepted: confirm with the nonce within the validity
  kRefusedUnhealthy = 2,
  kRefusedWrongMode = 3,
  kRefusedFailsafe = 4,
  kNoChallenge = 5,  ///< arm confirm without an open challenge
  kWrongNonce = 6,   ///< arm confirm with another nonce: the challenge is cancelled
  kExpired = 7,      ///< arm confirm after the challenge's validity
  kBadMac = 8,
  kStaleFreshness = 9,
  kBadArgument = 10,  ///< unknown controller or trajectory id
};
inline constexpr std::size_t kCommandOutcomeCount = 11;
std::string_view to_string(CommandOutcome outcome);
enum class VehicleMode : std::uint8_t {
  kInit = 0,
  kDisarmed = 1,
  kArmedHold = 2,
  kTracking = 3,
  kFailsafe = 4,
};
enum class NodeState : std::uint8_t {
  kBooting = 0,
  kOperational = 1,
  kDegraded = 2,
  kFault = 3,
  kStopping = 4,
};
enum class Health : std::uint8_t { kOk = 0, kWarning = 1, kError = 2, kCritical = 3 };

/// Controller ids on the wire equal auv::control::ControllerKind values (0 full_model,
/// 1 nominal_gsta, 2 gsta_tde, 3 pid); hal/ does not depend on control/.
using ControllerId = std::uint8_t;

struct Sync {
  std::uint32_t step_index = 0;   ///< modulo 2^20
  std::uint32_t sim_time_ms = 0;  ///< bus time of this step
  friend constexpr bool operator==(const Sync&, const Sync&) = default;
};
/// Firmware time carried by TimeSync: 44 bits of us (wraps after 203 days).
inline constexpr std::uint64_t kTimeSyncTimeModulo_us = std::uint64_t{1} << 44U;
inline constexpr std::uint8_t kTimeSyncSequenceModulo = 128;
struct TimeSync {
  bool previous_valid = false;  ///< false on the first TimeSync and after a failed transmission
  std::uint8_t sequence = 0;    ///< modulo 2^7
  std::uint64_t previous_time_us = 0;  ///< firmware time of TimeSync sequence - 1, modulo 2^44
  friend constexpr bool operator==(const TimeSync&, const TimeSync&) = default;
};
struct Command {
  CommandCode command = CommandCode::kHold;
  ControllerId controller = 0;     ///< used by kSelectController
  std::uint8_t trajectory_id = 0;  ///< used by kStartTrajectory
  std::uint32_t auth = 0;          ///< 24 bits: plain arm confirm's nonce, or the MAC
  std::uint16_t freshness = 0;     ///< 12 bits: authenticated mode's freshness, low bits
  friend constexpr bool operator==(const Command&, const Command&) = default;
};
/// Follows a Sync in authenticated mode (hal/authority.hpp sync_mac).
struct SyncAuth {
  std::uint32_t mac = 0;              ///< 24 bits
  std::uint16_t sim_time_low_ms = 0;  ///< low 16 bits of the Sync's sim_time
  friend constexpr bool operator==(const SyncAuth&, const SyncAuth&) = default;
};
struct CommandReply {
  CommandCode command = CommandCode::kHold;
  CommandOutcome outcome = CommandOutcome::kAccepted;
  std::uint8_t causes = 0;        ///< 4 bits: active failsafe trigger causes
  std::uint32_t nonce = 0;        ///< 24 bits; kChallenge only
  std::uint16_t validity_ms = 0;  ///< kChallenge only
  friend constexpr bool operator==(const CommandReply&, const CommandReply&) = default;
};
struct ThrusterSetpoints {
  /// 0: thrusters 0..2 (ID 0x100), 1: thrusters 3..5 (0x101), 2: thrusters 6..7 (0x102; the
  /// third slot is not sent and decodes as 0)
  std::uint8_t group = 0;
  bool armed = false;
  std::array<double, kThrustersPerSetpointFrame> thrust_n{};  ///< thruster 3*group + i, N
  friend constexpr bool operator==(const ThrusterSetpoints&, const ThrusterSetpoints&) = default;
};
struct Ahrs {
  bool valid = false;
  std::uint16_t sample_time_ms = 0;  ///< low 14 bits of bus time
  double heading_rad = 0.0;          ///< psi; encoded wrapped into [0, 2 pi)
  double yaw_rate_rad_s = 0.0;
  friend constexpr bool operator==(const Ahrs&, const Ahrs&) = default;
};
/// Sent right after the Ahrs frame of the same sample instant (same sample_time).
struct AhrsMotion {
  bool valid = false;
  std::uint16_t sample_time_ms = 0;    ///< low 14 bits of bus time
  std::array<double, 3> accel_m_s2{};  ///< body x, y, z (down), gravity removed
  friend constexpr bool operator==(const AhrsMotion&, const AhrsMotion&) = default;
};
struct PressureDepth {
  bool valid = false;
  std::uint16_t sample_time_ms = 0;
  double depth_m = 0.0;  ///< positive down
  friend constexpr bool operator==(const PressureDepth&, const PressureDepth&) = default;
};
struct DvlVelocity {
  bool bottom_lock = false;
  std::uint16_t sample_time_ms = 0;
  double u_m_s = 0.0;
  double v_m_s = 0.0;
  double w_m_s = 0.0;
  friend constexpr bool operator==(const DvlVelocity&, const DvlVelocity&) = default;
};
struct PositionFix {
  bool valid = false;
  std::uint16_t sample_time_ms = 0;
  double x_m = 0.0;  ///< north of the mission origin
  double y_m = 0.0;  ///< east of the mission origin
  friend constexpr bool operator==(const PositionFix&, const PositionFix&) = default;
};
struct ThrusterTelemetry {
  std::uint8_t thruster = 0;  ///< 0..7, selects ID 0x300 + thruster
  bool armed = false;
  double thrust_n = 0.0;
  double current_a = 0.0;
  std::uint8_t fault_flags = 0;
  friend constexpr bool operator==(const ThrusterTelemetry&, const ThrusterTelemetry&) = default;
};
struct ControllerStatus {
  VehicleMode mode = VehicleMode::kInit;
  ControllerId controller = 0;
  std::uint8_t trajectory_id = 0;
  std::uint32_t step_index = 0;  ///< modulo 2^20
  std::uint16_t loop_time_us = 0;
  friend constexpr bool operator==(const ControllerStatus&, const ControllerStatus&) = default;
};
struct ControllerSigma {
  std::array<double, 4> sigma{};  ///< [m/s, m/s, m/s, rad/s]
  friend constexpr bool operator==(const ControllerSigma&, const ControllerSigma&) = default;
};
struct ControllerError {
  std::array<double, 4> error{};  ///< [m, m, m, rad]
  friend constexpr bool operator==(const ControllerError&, const ControllerError&) = default;
};
struct ControllerFaults {
  std::uint8_t failsafe_reason = 0;  ///< 0..15
  std::uint16_t overrun_count = 0;
  std::uint16_t rx_reject_count = 0;
  std::uint8_t stale_sensor_count = 0;
  std::uint8_t nonfinite_count = 0;  ///< modulo 16 on the wire
  std::uint8_t saturated_mask = 0;   ///< 4 bits
  friend constexpr bool operator==(const ControllerFaults&, const ControllerFaults&) = default;
};
/// Scheduler statistics since the loop started, in us (1 us resolution; the means saturate at
/// 1023 us, the maxima at 65535 us).
struct LoopTiming {
  std::uint16_t jitter_mean_us = 0;
  std::uint16_t compute_mean_us = 0;
  std::uint16_t jitter_max_us = 0;
  std::uint16_t compute_max_us = 0;
  friend constexpr bool operator==(const LoopTiming&, const LoopTiming&) = default;
};
struct Heartbeat {
  std::uint8_t node_id = 0;  ///< selects ID 0x700 + node_id
  NodeState state = NodeState::kBooting;
  std::uint32_t uptime_s = 0;  ///< 24 bits on the wire (saturates at 194 days)
  Health health = Health::kOk;
  std::uint8_t rx_error_count = 0;
  std::uint8_t tx_error_count = 0;
  friend constexpr bool operator==(const Heartbeat&, const Heartbeat&) = default;
};

using AnyMessage =
    std::variant<std::monostate, Sync, TimeSync, Command, ThrusterSetpoints, Ahrs, AhrsMotion,
                 PressureDepth, DvlVelocity, PositionFix, ThrusterTelemetry, ControllerStatus,
                 ControllerSigma, ControllerError, ControllerFaults, LoopTiming, Heartbeat,
                 SyncAuth, CommandReply>;

/// Physical signal values of one message, in table order.
using SignalValues = std::array<double, kMaxSignals>;

// MessageTraits<M>: kind, instance, and the mapping between a typed message and its signal values.
template <typename M>
struct MessageTraits;

namespace detail {
inline constexpr double kTwoPi = 6.283185307179586;
constexpr double wrap_0_2pi(double a) {
  if (!(a == a) || a > 1e9 || a < -1e9) {
    return a;  // non-finite or absurd: left for the encoder to refuse or saturate
  }
  const auto turns = static_cast<std::int64_t>(a / kTwoPi);
  double r = a - static_cast<double>(turns) * kTwoPi;
  if (r < 0.0) {
    r += kTwoPi;
  }
  if (r >= kTwoPi) {
    r -= kTwoPi;
  }
  return r;
}
template <typename T>
constexpr T to_uint(double v) {
  return static_cast<T>(static_cast<std::int64_t>(v));
}
}  // namespace detail

template <>
struct MessageTraits<Sync> {
  static constexpr MessageKind kKind = MessageKind::kSync;
  static constexpr std::uint8_t instance(const Sync&) { return 0; }
  static constexpr void to_values(const Sync& m, SignalValues& v) {
    v[0] = static_cast<double>(m.step_index & 0xFFFFFU);
    v[1] = static_cast<double>(m.sim_time_ms);
  }
  static constexpr Sync from_values(const SignalValues& v, std::uint8_t) {
    return {detail::to_uint<std::uint32_t>(v[0]), detail::to_uint<std::uint32_t>(v[1])};
  }
};
template <>
struct MessageTraits<TimeSync> {
  static constexpr MessageKind kKind = MessageKind::kTimeSync;
  static constexpr std::uint8_t instance(const TimeSync&) { return 0; }
  static constexpr void to_values(const TimeSync& m, SignalValues& v) {
    const std::uint64_t t = m.previous_time_us % kTimeSyncTimeModulo_us;
    v[0] = m.previous_valid ? 1.0 : 0.0;
    v[1] = static_cast<double>(m.sequence % kTimeSyncSequenceModulo);
    v[2] = static_cast<double>(t & 0xFFFFFFFFULL);
    v[3] = static_cast<double>(t - (t & 0xFFFFFFFFULL));
  }
  static constexpr TimeSync from_values(const SignalValues& v, std::uint8_t) {
    return {v[0] != 0.0, detail::to_uint<std::uint8_t>(v[1]),
            detail::to_uint<std::uint64_t>(v[2]) + detail::to_uint<std::uint64_t>(v[3])};
  }
};
template <>
struct MessageTraits<Command> {
  static constexpr MessageKind kKind = MessageKind::kCommand;
  static constexpr std::uint8_t instance(const Command&) { return 0; }
  static constexpr void to_values(const Command& m, SignalValues& v) {
    v[0] = static_cast<double>(m.command);
    v[1] = m.controller;
    v[2] = m.trajectory_id;
    v[3] = static_cast<double>(m.auth & 0xFFFFFFU);
    v[4] = static_cast<double>(m.freshness & 0xFFFU);
  }
  static constexpr Command from_values(const SignalValues& v, std::uint8_t) {
    return {static_cast<CommandCode>(detail::to_uint<std::uint8_t>(v[0])),
            detail::to_uint<std::uint8_t>(v[1]), detail::to_uint<std::uint8_t>(v[2]),
            detail::to_uint<std::uint32_t>(v[3]), detail::to_uint<std::uint16_t>(v[4])};
  }
};
template <>
struct MessageTraits<SyncAuth> {
  static constexpr MessageKind kKind = MessageKind::kSyncAuth;
  static constexpr std::uint8_t instance(const SyncAuth&) { return 0; }
  static constexpr void to_values(const SyncAuth& m, SignalValues& v) {
    v[0] = static_cast<double>(m.mac & 0xFFFFFFU);
    v[1] = m.sim_time_low_ms;
  }
  static constexpr SyncAuth from_values(const SignalValues& v, std::uint8_t) {
    return {detail::to_uint<std::uint32_t>(v[0]), detail::to_uint<std::uint16_t>(v[1])};
  }
};
template <>
struct MessageTraits<CommandReply> {
  static constexpr MessageKind kKind = MessageKind::kCommandReply;
  static constexpr std::uint8_t instance(const CommandReply&) { return 0; }
  static constexpr void to_values(const CommandReply& m, SignalValues& v) {
    v[0] = static_cast<double>(m.command);
    v[1] = static_cast<double>(m.outcome);
    v[2] = m.causes & 0x0FU;
    v[3] = static_cast<double>(m.nonce & 0xFFFFFFU);
    v[4] = m.validity_ms;
  }
  static constexpr CommandReply from_values(const SignalValues& v, std::uint8_t) {
    return {static_cast<CommandCode>(detail::to_uint<std::uint8_t>(v[0])),
            static_cast<CommandOutcome>(detail::to_uint<std::uint8_t>(v[1])),
            detail::to_uint<std::uint8_t>(v[2]), detail::to_uint<std::uint32_t>(v[3]),
            detail::to_uint<std::uint16_t>(v[4])};
  }
};
template <>
struct MessageTraits<ThrusterSetpoints> {
  static constexpr MessageKind kKind = MessageKind::kThrusterSetpoints;
  static constexpr std::uint8_t instance(const ThrusterSetpoints& m) { return m.group; }
  static constexpr void to_values(const ThrusterSetpoints& m, SignalValues& v) {
    v[0] = m.armed ? 1.0 : 0.0;
    for (std::size_t i = 0; i < kThrustersPerSetpointFrame; ++i) {
      v[1 + i] = m.thrust_n[i];
    }
  }
  static constexpr ThrusterSetpoints from_values(const SignalValues& v, std::uint8_t instance) {
    ThrusterSetpoints m{};
    m.group = instance;
    m.armed = v[0] != 0.0;
    for (std::size_t i = 0; i < kThrustersPerSetpointFrame; ++i) {
      m.thrust_n[i] = v[1 + i];
    }
    return m;
  }
};
template <>
struct MessageTraits<Ahrs> {
  static constexpr MessageKind kKind = MessageKind::kAhrs;
  static constexpr std::uint8_t instance(const Ahrs&) { return 0; }
  static constexpr void to_values(const Ahrs& m, SignalValues& v) {
    v[0] = m.valid ? 1.0 : 0.0;
    v[1] = static_cast<double>(m.sample_time_ms % kSampleTimeModulo_ms);
    // Wrapped into [0, 2 pi); what would round up to 2 pi is sent as 0, the same direction, so
    // every heading has one encoding.
    const double heading = detail::wrap_0_2pi(m.heading_rad);
    v[2] = heading >= 6.28315 ? 0.0 : heading;
    v[3] = m.yaw_rate_rad_s;
  }
  static constexpr Ahrs from_values(const SignalValues& v, std::uint8_t) {
    return {v[0] != 0.0, detail::to_uint<std::uint16_t>(v[1]), v[2], v[3]};
  }
};
template <>
struct MessageTraits<AhrsMotion> {
  static constexpr MessageKind kKind = MessageKind::kAhrsMotion;
  static constexpr std::uint8_t instance(const AhrsMotion&) { return 0; }
  static constexpr void to_values(const AhrsMotion& m, SignalValues& v) {
    v[0] = m.valid ? 1.0 : 0.0;
    v[1] = static_cast<double>(m.sample_time_ms % kSampleTimeModulo_ms);
    v[2] = m.accel_m_s2[0];
    v[3] = m.accel_m_s2[1];
    v[4] = m.accel_m_s2[2];
  }
  static constexpr AhrsMotion from_values(const SignalValues& v, std::uint8_t) {
    return {v[0] != 0.0, detail::to_uint<std::uint16_t>(v[1]), {v[2], v[3], v[4]}};
  }
};
template <>
struct MessageTraits<PressureDepth> {
  static constexpr MessageKind kKind = MessageKind::kPressureDepth;
  static constexpr std::uint8_t instance(const PressureDepth&) { return 0; }
  static constexpr void to_values(const PressureDepth& m, SignalValues& v) {
    v[0] = m.valid ? 1.0 : 0.0;
    v[1] = static_cast<double>(m.sample_time_ms % kSampleTimeModulo_ms);
    v[2] = m.depth_m;
  }
  static constexpr PressureDepth from_values(const SignalValues& v, std::uint8_t) {
    return {v[0] != 0.0, detail::to_uint<std::uint16_t>(v[1]), v[2]};
  }
};
template <>
struct MessageTraits<DvlVelocity> {
  static constexpr MessageKind kKind = MessageKind::kDvlVelocity;
  static constexpr std::uint8_t instance(const DvlVelocity&) { return 0; }
  static constexpr void to_values(const DvlVelocity& m, SignalValues& v) {
    v[0] = m.bottom_lock ? 1.0 : 0.0;
    v[1] = static_cast<double>(m.sample_time_ms % kSampleTimeModulo_ms);
    v[2] = m.u_m_s;
    v[3] = m.v_m_s;
    v[4] = m.w_m_s;
  }
  static constexpr DvlVelocity from_values(const SignalValues& v, std::uint8_t) {
    return {v[0] != 0.0, detail::to_uint<std::uint16_t>(v[1]), v[2], v[3], v[4]};
  }
};
template <>
struct MessageTraits<PositionFix> {
  static constexpr MessageKind kKind = MessageKind::kPositionFix;
  static constexpr std::uint8_t instance(const PositionFix&) { return 0; }
  static constexpr void to_values(const PositionFix& m, SignalValues& v) {
    v[0] = m.valid ? 1.0 : 0.0;
    v[1] = static_cast<double>(m.sample_time_ms % kSampleTimeModulo_ms);
    v[2] = m.x_m;
    v[3] = m.y_m;
  }
  static constexpr PositionFix from_values(const SignalValues& v, std::uint8_t) {
    return {v[0] != 0.0, detail::to_uint<std::uint16_t>(v[1]), v[2], v[3]};
  }
};
template <>
struct MessageTraits<ThrusterTelemetry> {
  static constexpr MessageKind kKind = MessageKind::kThrusterTelemetry;
  static constexpr std::uint8_t instance(const ThrusterTelemetry& m) { return m.thruster; }
  static constexpr void to_values(const ThrusterTelemetry& m, SignalValues& v) {
    v[0] = m.armed ? 1.0 : 0.0;
    v[1] = m.thrust_n;
    v[2] = m.current_a;
    v[3] = m.fault_flags;
  }
  static constexpr ThrusterTelemetry from_values(const SignalValues& v, std::uint8_t instance) {
    return {instance, v[0] != 0.0, v[1], v[2], detail::to_uint<std::uint8_t>(v[3])};
  }
};
template <>
struct MessageTraits<ControllerStatus> {
  static constexpr MessageKind kKind = MessageKind::kControllerStatus;
  static constexpr std::uint8_t instance(const ControllerStatus&) { return 0; }
  static constexpr void to_values(const ControllerStatus& m, SignalValues& v) {
    v[0] = static_cast<double>(m.mode);
    v[1] = m.controller;
    v[2] = m.trajectory_id;
    v[3] = static_cast<double>(m.step_index & 0xFFFFFU);
    v[4] = m.loop_time_us;
  }
  static constexpr ControllerStatus from_values(const SignalValues& v, std::uint8_t) {
    return {static_cast<VehicleMode>(detail::to_uint<std::uint8_t>(v[0])),
            detail::to_uint<std::uint8_t>(v[1]), detail::to_uint<std::uint8_t>(v[2]),
            detail::to_uint<std::uint32_t>(v[3]), detail::to_uint<std::uint16_t>(v[4])};
  }
};
template <>
struct MessageTraits<ControllerSigma> {
  static constexpr MessageKind kKind = MessageKind::kControllerSigma;
  static constexpr std::uint8_t instance(const ControllerSigma&) { return 0; }
  static constexpr void to_values(const ControllerSigma& m, SignalValues& v) {
    for (std::size_t i = 0; i < 4; ++i) {
      v[i] = m.sigma[i];
    }
  }
  static constexpr ControllerSigma from_values(const SignalValues& v, std::uint8_t) {
    return {{v[0], v[1], v[2], v[3]}};
  }
};
template <>
struct MessageTraits<ControllerError> {
  static constexpr MessageKind kKind = MessageKind::kControllerError;
  static constexpr std::uint8_t instance(const ControllerError&) { return 0; }
  static constexpr void to_values(const ControllerError& m, SignalValues& v) {
    for (std::size_t i = 0; i < 4; ++i) {
      v[i] = m.error[i];
    }
  }
  static constexpr ControllerError from_values(const SignalValues& v, std::uint8_t) {
    return {{v[0], v[1], v[2], v[3]}};
  }
};
template <>
struct MessageTraits<ControllerFaults> {
  static constexpr MessageKind kKind = MessageKind::kControllerFaults;
  static constexpr std::uint8_t instance(const ControllerFaults&) { return 0; }
  static constexpr void to_values(const ControllerFaults& m, SignalValues& v) {
    v[0] = m.failsafe_reason;
    v[1] = m.overrun_count;
    v[2] = m.rx_reject_count;
    v[3] = m.stale_sensor_count;
    v[4] = m.nonfinite_count & 0x0FU;
    v[5] = m.saturated_mask;
  }
  static constexpr ControllerFaults from_values(const SignalValues& v, std::uint8_t) {
    return {detail::to_uint<std::uint8_t>(v[0]),  detail::to_uint<std::uint16_t>(v[1]),
            detail::to_uint<std::uint16_t>(v[2]), detail::to_uint<std::uint8_t>(v[3]),
            detail::to_uint<std::uint8_t>(v[4]),  detail::to_uint<std::uint8_t>(v[5])};
  }
};
template <>
struct MessageTraits<LoopTiming> {
  static constexpr MessageKind kKind = MessageKind::kLoopTiming;
  static constexpr std::uint8_t instance(const LoopTiming&) { return 0; }
  static constexpr void to_values(const LoopTiming& m, SignalValues& v) {
    v[0] = m.jitter_mean_us;
    v[1] = m.compute_mean_us;
    v[2] = m.jitter_max_us;
    v[3] = m.compute_max_us;
  }
  static constexpr LoopTiming from_values(const SignalValues& v, std::uint8_t) {
    return {detail::to_uint<std::uint16_t>(v[0]), detail::to_uint<std::uint16_t>(v[1]),
            detail::to_uint<std::uint16_t>(v[2]), detail::to_uint<std::uint16_t>(v[3])};
  }
};
template <>
struct MessageTraits<Heartbeat> {
  static constexpr MessageKind kKind = MessageKind::kHeartbeat;
  static constexpr std::uint8_t instance(const Heartbeat& m) { return m.node_id; }
  static constexpr void to_values(const Heartbeat& m, SignalValues& v) {
    v[0] = static_cast<double>(m.state);
    v[1] = static_cast<double>(m.uptime_s);
    v[2] = static_cast<double>(m.health);
    v[3] = m.rx_error_count;
    v[4] = m.tx_error_count;
  }
  static constexpr Heartbeat from_values(const SignalValues& v, std::uint8_t instance) {
    return {instance,
            static_cast<NodeState>(detail::to_uint<std::uint8_t>(v[0])),
            detail::to_uint<std::uint32_t>(v[1]),
            static_cast<Health>(detail::to_uint<std::uint8_t>(v[2])),
            detail::to_uint<std::uint8_t>(v[3]),
            detail::to_uint<std::uint8_t>(v[4])};
  }
};

// ---------------------------------------------------------------------------------------------
// Codec
// ---------------------------------------------------------------------------------------------

enum class EncodeStatus : std::uint8_t {
  kOk = 0,
  kClamped,      ///< a value was outside its range and was saturated; the frame is valid
  kNotFinite,    ///< a value was NaN or infinite; `frame` is empty (len 0) and must not be sent
  kBadInstance,  ///< group / thruster / node id has no CAN ID; `frame` is empty
};

struct Encoded {
  CanFrame frame{};
  EncodeStatus status = EncodeStatus::kOk;
};

/// Why a received frame was refused. The order is the order of the checks.
enum class RejectReason : std::uint8_t {
  kNone = 0,
  kUnsupportedFrame,  ///< extended, remote or error frame
  kUnknownId,         ///< no message has this ID (or not the kind the caller asked for)
  kWrongLength,       ///< DLC is not 8
  kBadCrc,            ///< CRC over data ID and payload does not match byte 0
  kRepeatedCounter,   ///< counter equal to the previous frame's on this ID (LinkReceiver)
  kSkippedCounter,    ///< counter jumped by more than the allowed delta (LinkReceiver)
  kOutOfRange,        ///< a signal's raw value lies outside its [min, max]
  kCount,
};
inline constexpr std::size_t kRejectReasonCount = static_cast<std::size_t>(RejectReason::kCount);
std::string_view to_string(RejectReason reason);

namespace detail {
constexpr std::uint64_t load_le(const CanFrame& f) {
  std::uint64_t bits = 0;
  for (std::size_t i = 0; i < kFrameLength; ++i) {
    bits |= static_cast<std::uint64_t>(f.data[i]) << (8U * i);
  }
  return bits;
}
constexpr void store_le(std::uint64_t bits, CanFrame& f) {
  for (std::size_t i = 0; i < kFrameLength; ++i) {
    f.data[i] = static_cast<std::uint8_t>((bits >> (8U * i)) & 0xFFU);
  }
}
constexpr std::uint8_t frame_crc(std::uint16_t id_of_data, const CanFrame& f) {
  const std::array<std::uint8_t, 2> id_bytes{static_cast<std::uint8_t>(id_of_data & 0xFFU),
                                             static_cast<std::uint8_t>(id_of_data >> 8U)};
  std::uint8_t reg = crc8_j1850_update(kCrc8J1850Init, id_bytes);
  reg = crc8_j1850_update(reg, std::span<const std::uint8_t>(f.data).subspan(1, kFrameLength - 1));
  return static_cast<std::uint8_t>(reg ^ kCrc8J1850XorOut);
}
constexpr std::int64_t extract_raw(std::uint64_t bits, const SignalSpec& s) {
  const std::uint64_t mask = (std::uint64_t{1} << s.length) - 1U;
  const std::uint64_t u = (bits >> s.start_bit) & mask;
  if (s.is_signed && (u & (std::uint64_t{1} << (s.length - 1U))) != 0) {
    return static_cast<std::int64_t>(u) - (std::int64_t{1} << s.length);
  }
  return static_cast<std::int64_t>(u);
}
}  // namespace detail

/// The CRC byte 0 must hold for `frame` sent as `spec` (data ID of spec, bytes 1..7 of frame).
constexpr std::uint8_t compute_crc(const MessageSpec& spec, const CanFrame& frame) {
  return detail::frame_crc(data_id(spec), frame);
}

/// Pack already-computed signal values of `spec` with `counter` (taken modulo 16) into a frame.
constexpr Encoded encode_values(const MessageSpec& spec, const SignalValues& values,
                                std::uint8_t counter) {
  Encoded out{};
  std::uint64_t bits = static_cast<std::uint64_t>(counter % kCounterModulo) << 8U;
  for (std::size_t i = 0; i < spec.signals.size(); ++i) {
    const SignalSpec& s = spec.signals[i];
    const double v = values[i];
    if (!(v == v) || v > 1e300 || v < -1e300) {
      out.status = EncodeStatus::kNotFinite;
      out.frame = CanFrame{};
      return out;
    }
    const double scaled = (v - s.offset) / s.factor;
    std::int64_t raw = 0;
    if (scaled < static_cast<double>(raw_min(s))) {
      raw = raw_min(s);
      if (scaled < static_cast<double>(raw_min(s)) - 0.5) {
        out.status = EncodeStatus::kClamped;
      }
    } else if (scaled > static_cast<double>(raw_max(s))) {
      raw = raw_max(s);
      if (scaled > static_cast<double>(raw_max(s)) + 0.5) {
        out.status = EncodeStatus::kClamped;
      }
    } else {
      raw = detail::round_half_away(scaled);
      raw = raw < raw_min(s) ? raw_min(s) : (raw > raw_max(s) ? raw_max(s) : raw);
    }
    const std::uint64_t mask = (std::uint64_t{1} << s.length) - 1U;
    bits |= (static_cast<std::uint64_t>(raw) & mask) << s.start_bit;
  }
  out.frame.id = spec.id;
  out.frame.len = kFrameLength;
  detail::store_le(bits, out.frame);
  out.frame.data[0] = detail::frame_crc(data_id(spec), out.frame);
  return out;
}

/// Encode a typed message. `counter` is the sender's rolling counter for this CAN ID (the caller
/// increments it per frame sent; only its low 4 bits are used).
template <typename M>
constexpr Encoded encode(const M& msg, std::uint8_t counter) {
  const std::size_t index = find_index(MessageTraits<M>::kKind, MessageTraits<M>::instance(msg));
  if (index == kNoMessage) {
    return {CanFrame{}, EncodeStatus::kBadInstance};
  }
  SignalValues values{};
  MessageTraits<M>::to_values(msg, values);
  return encode_values(kMessages[index], values, counter);
}

/// Result of the stateless checks (everything except the counter sequence).
struct ValuesDecoded {
  const MessageSpec* spec = nullptr;  ///< set from kUnknownId on (ID known)
  RejectReason reason = RejectReason::kNone;
  std::uint8_t counter = 0;                     ///< valid once the CRC passed
  SignalValues values{};                        ///< physical values, valid when reason is kNone
  std::array<std::int64_t, kMaxSignals> raw{};  ///< raw values, valid from the CRC check on
};

/// Stateless decode: frame type, ID, length, CRC, then signal ranges. Raw and physical values are
/// filled even when a range check fails, so tools can show what was on the wire.
constexpr ValuesDecoded decode_values(const CanFrame& frame) {
  ValuesDecoded out{};
  if (frame.extended || frame.rtr || frame.error) {
    out.reason = RejectReason::kUnsupportedFrame;
    return out;
  }
  const std::size_t index = find_index(frame.id);
  if (index == kNoMessage) {
    out.reason = RejectReason::kUnknownId;
    return out;
  }
  out.spec = &kMessages[index];
  if (frame.len != kFrameLength) {
    out.reason = RejectReason::kWrongLength;
    return out;
  }
  if (detail::frame_crc(data_id(*out.spec), frame) != frame.data[0]) {
    out.reason = RejectReason::kBadCrc;
    return out;
  }
  out.counter = static_cast<std::uint8_t>(frame.data[1] & 0x0FU);
  const std::uint64_t bits = detail::load_le(frame);
  for (std::size_t i = 0; i < out.spec->signals.size(); ++i) {
    const SignalSpec& s = out.spec->signals[i];
    const std::int64_t raw = detail::extract_raw(bits, s);
    out.raw[i] = raw;
    out.values[i] = static_cast<double>(raw) * s.factor + s.offset;
    if (raw < raw_min(s) || raw > raw_max(s)) {
      out.reason = RejectReason::kOutOfRange;
    }
  }
  return out;
}

template <typename M>
struct DecodeResult {
  M msg{};
  RejectReason reason = RejectReason::kNone;
  std::uint8_t counter = 0;
  constexpr bool ok() const { return reason == RejectReason::kNone; }
};

/// Stateless typed decode; a frame of another message kind gives kUnknownId. Counter sequence is
/// not checked here (see LinkReceiver).
template <typename M>
constexpr DecodeResult<M> decode(const CanFrame& frame) {
  DecodeResult<M> out{};
  const ValuesDecoded d = decode_values(frame);
  out.reason = d.reason;
  out.counter = d.counter;
  const bool id_known =
      d.reason != RejectReason::kUnsupportedFrame && d.reason != RejectReason::kUnknownId;
  if (id_known && d.spec->kind != MessageTraits<M>::kKind) {
    out.reason = RejectReason::kUnknownId;
  }
  if (out.reason == RejectReason::kNone) {
    out.msg = MessageTraits<M>::from_values(d.values, d.spec->instance);
  }
  return out;
}

/// A sender's rolling counters, one per CAN ID: encode() uses the ID's next counter and advances
/// it only when a frame came out, so a refused message leaves no gap. Allocation-free.
class TxCounters {
 public:
  template <typename M>
  constexpr Encoded encode(const M& msg) {
    const std::size_t index = find_index(MessageTraits<M>::kKind, MessageTraits<M>::instance(msg));
    if (index == kNoMessage) {
      return {CanFrame{}, EncodeStatus::kBadInstance};
    }
    std::uint8_t& counter = counters_[kMessages[index].id];
    const Encoded e = proto::encode(msg, counter);
    if (e.status == EncodeStatus::kOk || e.status == EncodeStatus::kClamped) {
      counter = static_cast<std::uint8_t>((counter + 1U) % kCounterModulo);
    }
    return e;
  }
  constexpr std::uint8_t next(std::uint32_t id) const {
    return id <= kMaxStandardId ? counters_[id] : 0;
  }

 private:
  std::array<std::uint8_t, kMaxStandardId + 1> counters_{};
};

struct AnyDecoded {
  AnyMessage msg{};                   ///< std::monostate unless reason is kNone
  const MessageSpec* spec = nullptr;  ///< nullptr for unknown IDs and unsupported frames
  RejectReason reason = RejectReason::kNone;
  std::uint8_t counter = 0;
  constexpr bool ok() const { return reason == RejectReason::kNone; }
};

/// Build the typed message for a spec kind from decoded values.
constexpr AnyMessage make_message(const MessageSpec& spec, const SignalValues& v) {
  switch (spec.kind) {
    case MessageKind::kSync:
      return MessageTraits<Sync>::from_values(v, spec.instance);
    case MessageKind::kTimeSync:
      return MessageTraits<TimeSync>::from_values(v, spec.instance);
    case MessageKind::kCommand:
      return MessageTraits<Command>::from_values(v, spec.instance);
    case MessageKind::kThrusterSetpoints:
      return MessageTraits<ThrusterSetpoints>::from_values(v, spec.instance);
    case MessageKind::kAhrs:
      return MessageTraits<Ahrs>::from_values(v, spec.instance);
    case MessageKind::kAhrsMotion:
      return MessageTraits<AhrsMotion>::from_values(v, spec.instance);
    case MessageKind::kPressureDepth:
      return MessageTraits<PressureDepth>::from_values(v, spec.instance);
    case MessageKind::kDvlVelocity:
      return MessageTraits<DvlVelocity>::from_values(v, spec.instance);
    case MessageKind::kPositionFix:
      return MessageTraits<PositionFix>::from_values(v, spec.instance);
    case MessageKind::kThrusterTelemetry:
      return MessageTraits<ThrusterTelemetry>::from_values(v, spec.instance);
    case MessageKind::kControllerStatus:
      return MessageTraits<ControllerStatus>::from_values(v, spec.instance);
    case MessageKind::kControllerSigma:
      return MessageTraits<ControllerSigma>::from_values(v, spec.instance);
    case MessageKind::kControllerError:
      return MessageTraits<ControllerError>::from_values(v, spec.instance);
    case MessageKind::kControllerFaults:
      return MessageTraits<ControllerFaults>::from_values(v, spec.instance);
    case MessageKind::kLoopTiming:
      return MessageTraits<LoopTiming>::from_values(v, spec.instance);
    case MessageKind::kHeartbeat:
      return MessageTraits<Heartbeat>::from_values(v, spec.instance);
    case MessageKind::kSyncAuth:
      return MessageTraits<SyncAuth>::from_values(v, spec.instance);
    case MessageKind::kCommandReply:
      return MessageTraits<CommandReply>::from_values(v, spec.instance);
    case MessageKind::kCount:
      break;
  }
  return std::monostate{};
}

/// Stateless decode of any protocol frame.
constexpr AnyDecoded decode_any(const CanFrame& frame) {
  AnyDecoded out{};
  const ValuesDecoded d = decode_values(frame);
  out.spec = d.spec;
  out.reason = d.reason;
  out.counter = d.counter;
  if (d.reason == RejectReason::kNone) {
    out.msg = make_message(*d.spec, d.values);
  }
  return out;
}

}  // namespace auv::hal::proto
