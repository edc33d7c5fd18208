// The AUV wire protocol's codec: hand-written, generic over the generated tables
// (auv/protocol/messages.hpp, from protocol/auv.dbc). Table lookups, the E2E CRC, pack/unpack of
// signal values, typed encode/decode through MessageTraits, and the per-ID rolling counters.
// The frame layout is in auv/protocol/spec.hpp; docs/protocol.md explains the design.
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

#include "auv/protocol/can_frame.hpp"
#include "auv/protocol/crc8.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/protocol/spec.hpp"

namespace auv::proto {

// ---------------------------------------------------------------------------------------------
// Table lookups and validation
// ---------------------------------------------------------------------------------------------

/// The value names of a signal, or an empty span.
constexpr std::span<const ValueName> value_names(MessageKind kind, std::string_view signal) {
  for (const ValueTable& t : kValueTables) {
    if (t.kind == kind && t.signal == signal) {
      return t.names;
    }
  }
  return {};
}

/// The bit names of a mask signal (DBC CppBits; ValueName::raw is the bit index), or an empty
/// span.
constexpr std::span<const ValueName> bit_names(MessageKind kind, std::string_view signal) {
  for (const ValueTable& t : kBitTables) {
    if (t.kind == kind && t.signal == signal) {
      return t.names;
    }
  }
  return {};
}

/// Index of a signal in a signal table by its DBC name, or table.size() when absent.
constexpr std::size_t signal_index(std::span<const SignalSpec> table, std::string_view name) {
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (table[i].name == name) {
      return i;
    }
  }
  return table.size();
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

/// Instances a kind has in kMessages.
constexpr std::size_t instance_count(MessageKind kind) {
  std::size_t n = 0;
  for (const MessageSpec& m : kMessages) {
    n += m.kind == kind ? 1U : 0U;
  }
  return n;
}
// The named constants of protocol_spec.hpp agree with the tables generated from the DBC.
static_assert(instance_count(MessageKind::kThrusterTelemetry) == kThrusterCount);
static_assert(instance_count(MessageKind::kThrusterSetpoints) == kSetpointGroups);
static_assert(std::tuple_size_v<decltype(ThrusterSetpoints::thrust_n)> ==
              kThrustersPerSetpointFrame);
static_assert(instance_count(MessageKind::kHeartbeat) == kNodeCount);
static_assert(tables::kAhrs[tables::AhrsSignal::kSampleTime].max + 1.0 == kSampleTimeModulo_ms);
static_assert(tables::kTimeSync[tables::TimeSyncSignal::kSequence].max + 1.0 ==
              kTimeSyncSequenceModulo);
static_assert(tables::kTimeSync[tables::TimeSyncSignal::kPreviousTimeHigh].max +
                  tables::kTimeSync[tables::TimeSyncSignal::kPreviousTimeHigh].factor ==
              static_cast<double>(kTimeSyncTimeModulo_us));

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

/// The bits of a frame that carry something: the header (CRC and counter, bits 0..11) and every
/// signal of `spec`. The rest are reserved: sent as 0, and a frame with one set is refused
/// (RejectReason::kReservedBits).
constexpr std::uint64_t used_bits(const MessageSpec& spec) {
  std::uint64_t used = (std::uint64_t{1} << 12U) - 1U;
  for (const SignalSpec& s : spec.signals) {
    used |= ((std::uint64_t{1} << s.length) - 1U) << s.start_bit;
  }
  return used;
}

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
  /// A bit no signal uses is set: the protocol sends reserved bits as 0 (docs/protocol.md,
  /// "Reserved bits"), so a random frame that passed the CRC, or a frame of another protocol
  /// version, is refused before its counter or values are judged.
  kReservedBits,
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

/// Range markers (docs/protocol.md, "Range markers"): a signal whose two extreme raw values are
/// reserved, so that a value past its range is flagged, never clipped silently. A value inside
/// the range is sent at most one raw step inside it; a value at or past an end is sent as that
/// end itself. A receiver decoding an end (is_range_marker) knows the true value was at or
/// beyond it (ControllerError's errors: -4.096 m means "-4.096 m or less"). NaN passes through
/// (the encoder refuses it).
constexpr double with_range_marker(const SignalSpec& s, double v) {
  if (!(v == v))
    return v;
  if (v <= s.min)
    return s.min;
  if (v >= s.max)
    return s.max;
  const double inner_lo = s.min + s.factor;
  const double inner_hi = s.max - s.factor;
  return v < inner_lo ? inner_lo : (v > inner_hi ? inner_hi : v);
}

/// True when a decoded value of a marked signal is one of its range markers.
constexpr bool is_range_marker(const SignalSpec& s, double decoded) {
  return decoded <= s.min + 0.5 * s.factor || decoded >= s.max - 0.5 * s.factor;
}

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
  if ((bits & ~used_bits(*out.spec)) != 0) {
    out.reason = RejectReason::kReservedBits;
    return out;
  }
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
  /// Make `counter` (mod 16) the next one sent on `id`: a sender joining a sequence it heard.
  constexpr void set_next(std::uint32_t id, std::uint8_t counter) {
    if (id <= kMaxStandardId) {
      counters_[id] = static_cast<std::uint8_t>(counter % kCounterModulo);
    }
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

}  // namespace auv::proto
