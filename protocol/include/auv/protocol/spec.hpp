// The vocabulary of the AUV wire protocol: frame constants, the SignalSpec / MessageSpec table
// types the generated tables (auv/protocol/messages.hpp, from protocol/auv.dbc) are written in,
// and the value conversions the generated MessageTraits use. docs/protocol.md explains the design.
//
// Every frame: classic CAN 2.0, 11-bit ID, DLC 8, Intel (little-endian) signals.
//   byte 0        CRC-8 SAE J1850 over (data ID low byte, data ID high byte, bytes 1..7)
//   byte 1 [3:0]  rolling counter 0..15
//   bits 12..63   payload signals (protocol/auv.dbc)
// Data ID (AUTOSAR E2E profile 1 style): kProtocolVersion << 11 | CAN ID, so a frame of another
// protocol version or a frame copied onto another ID fails its CRC.
//
// Real-time safety: everything in this header is constexpr, allocation-free and exception-free.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace auv::proto {

inline constexpr std::uint8_t kFrameLength = 8;
inline constexpr std::uint8_t kCounterModulo = 16;
/// Most payload signals in one message (the codec's fixed scratch capacity).
inline constexpr std::size_t kMaxSignals = 8;
/// Sensor sample times are the low 14 bits of bus time in ms; they wrap every 16.384 s.
inline constexpr std::uint16_t kSampleTimeModulo_ms = 1U << 14U;
/// Firmware time carried by TimeSync: 44 bits of us (wraps after 203 days).
inline constexpr std::uint64_t kTimeSyncTimeModulo_us = std::uint64_t{1} << 44U;
inline constexpr std::uint8_t kTimeSyncSequenceModulo = 128;
inline constexpr std::uint8_t kThrusterCount = 8;
inline constexpr std::uint8_t kThrustersPerSetpointFrame = 3;
inline constexpr std::uint8_t kSetpointGroups = 3;  ///< 3 + 3 + 2 thrusters
/// ThrusterTelemetry.faults bits (the DBC's signal comment; docs/protocol.md, ThrusterTelemetry).
inline constexpr std::uint8_t kEscFaultOvercurrent = 1U << 0U;
inline constexpr std::uint8_t kEscFaultOvertemperature = 1U << 1U;
inline constexpr std::uint8_t kEscFaultStall = 1U << 2U;
inline constexpr std::uint8_t kEscFaultSetpointTimeout = 1U << 3U;
// protocol_codec.hpp checks these against the generated tables (static_assert).

/// Controller ids on the wire equal auv::control::ControllerKind values (0 full_model,
/// 1 nominal_gsta, 2 gsta_tde, 3 pid, 4 gsta_known_inertia, 5 tdc); protocol/ does not
/// depend on control/ (tests/protocol/controller_ids_test.cpp checks that the two agree).
using ControllerId = std::uint8_t;

/// The message kinds; the enumerators are generated (protocol_messages.hpp).
enum class MessageKind : std::uint8_t;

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

/// Physical signal values of one message, in table order.
using SignalValues = std::array<double, kMaxSignals>;

namespace detail {
/// Nearest integer to `x`, halves away from zero (std::lround's rule, usable in constant
/// expressions). Exact: truncation gives t, and x - t is the fractional part of x, which a double
/// holds exactly, so no `x + 0.5` sum rounds 0.49999999999999994 up. Precondition: |x| < 2^63.
constexpr std::int64_t round_half_away(double x) {
  const auto truncated = static_cast<std::int64_t>(x);
  const double fraction = x - static_cast<double>(truncated);
  if (fraction >= 0.5) {
    return truncated + 1;
  }
  if (fraction <= -0.5) {
    return truncated - 1;
  }
  return truncated;
}
static_assert(round_half_away(2.5) == 3 && round_half_away(-2.5) == -3);
static_assert(round_half_away(0.49999999999999994) == 0 && round_half_away(-1.4) == -1);
constexpr std::int64_t raw_bits_min(const SignalSpec& s) {
  return s.is_signed ? -(std::int64_t{1} << (s.length - 1U)) : 0;
}
constexpr std::int64_t raw_bits_max(const SignalSpec& s) {
  return s.is_signed ? (std::int64_t{1} << (s.length - 1U)) - 1 : (std::int64_t{1} << s.length) - 1;
}

// Conversions the generated MessageTraits use (DBC attribute CppWrap, docs/protocol.md).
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
/// CppWrap "angle": `a` wrapped into [0, 2 pi); what would round up past the signal's maximum
/// (`limit` = max + factor / 2) is sent as 0, the same direction, so every angle has one encoding.
constexpr double wrap_angle_0_2pi(double a, double limit) {
  const double r = wrap_0_2pi(a);
  return r >= limit ? 0.0 : r;
}
/// CppWrap "modulo": the part of `value` a signal of `length` bits and integer factor `step`
/// carries: value mod (step * 2^length), less the part below step (which lower signals carry).
constexpr std::uint64_t modulo_part(std::uint64_t value, std::uint64_t step, unsigned length) {
  return value % (step << length) - value % step;
}
template <typename T>
constexpr T to_uint(double v) {
  return static_cast<T>(static_cast<std::int64_t>(v));
}
}  // namespace detail

/// An angle wrapped into [0, 2 pi), the heading's range on the wire; the project's one such wrap
/// (the signed one is control::wrap_pi, (-pi, pi]).
using detail::wrap_0_2pi;

/// Raw limits of a signal's physical [min, max].
constexpr std::int64_t raw_min(const SignalSpec& s) {
  return detail::round_half_away((s.min - s.offset) / s.factor);
}
constexpr std::int64_t raw_max(const SignalSpec& s) {
  return detail::round_half_away((s.max - s.offset) / s.factor);
}

/// Age of a measurement in ms, from the bus time now (ms) and the 14-bit sample time it carries.
/// Exact for ages below 16.384 s; a receiver that also checks its own reception time can tell
/// older frames apart.
constexpr std::uint16_t sample_age_ms(std::uint32_t now_ms, std::uint16_t sample_time_ms) {
  return static_cast<std::uint16_t>((now_ms - sample_time_ms) % kSampleTimeModulo_ms);
}

}  // namespace auv::proto
