// Shared helpers of the libFuzzer harnesses (tests/fuzz/, docs/testing.md "Fuzzing").
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "auv/protocol/can_frame.hpp"
#include "auv/protocol/codec.hpp"

namespace auv::fuzz {

/// Reads the fuzz input front to back; past the end every value is 0, so any input is a valid
/// program and a hand-written seed reads exactly as it is written (little-endian integers).
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool empty() const { return pos_ >= size_; }
  std::uint8_t u8() { return pos_ < size_ ? data_[pos_++] : std::uint8_t{0}; }
  std::uint16_t u16() {
    const auto lo = u8();
    return static_cast<std::uint16_t>(lo | (u8() << 8U));
  }
  std::uint32_t u32() {
    const std::uint32_t lo = u16();
    return lo | (static_cast<std::uint32_t>(u16()) << 16U);
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// A violated invariant: print it and abort, which libFuzzer reports as a crash with the input.
[[noreturn]] inline void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "fuzz invariant violated at %s:%d: %s\n", file, line, what);
  std::abort();
}

namespace proto = auv::proto;

/// Every signal of `spec` in its raw range, one u32 of the input each (a typed message: it passes
/// the codec's range check by construction).
inline proto::SignalValues in_range_values(const proto::MessageSpec& spec, Reader& in) {
  proto::SignalValues v{};
  for (std::size_t i = 0; i < spec.signals.size(); ++i) {
    const proto::SignalSpec& s = spec.signals[i];
    const std::int64_t lo = proto::raw_min(s);
    const std::int64_t span = proto::raw_max(s) - lo + 1;
    const std::int64_t raw = lo + static_cast<std::int64_t>(in.u32()) % span;
    v[i] = static_cast<double>(raw) * s.factor + s.offset;
  }
  return v;
}

/// Sets `value` on every signal of `spec` named `name`.
inline void set_signal(const proto::MessageSpec& spec, proto::SignalValues& v,
                       std::string_view name, double value) {
  for (std::size_t i = 0; i < spec.signals.size(); ++i) {
    if (spec.signals[i].name == name) {
      v[i] = value;
    }
  }
}

/// A frame of `spec` with the payload bytes 1..7 from the input, then sealed: the reserved bits
/// cleared (a frame with one set is refused before anything a harness checks; fuzz_codec covers
/// that rule), the counter nibble set to `counter` (when counter >= 0) and a valid CRC.
inline proto::CanFrame crc_valid_frame(const proto::MessageSpec& spec, Reader& in, int counter) {
  proto::CanFrame f{};
  f.id = spec.id;
  f.len = proto::kFrameLength;
  const std::uint64_t used = proto::used_bits(spec);
  for (std::size_t i = 1; i < f.data.size(); ++i) {
    f.data[i] = static_cast<std::uint8_t>(in.u8() & ((used >> (8U * i)) & 0xFFU));
  }
  if (counter >= 0) {
    f.data[1] = static_cast<std::uint8_t>((f.data[1] & 0xF0U) | static_cast<std::uint8_t>(counter));
  }
  f.data[0] = proto::compute_crc(spec, f);
  return f;
}

/// A typed message through `send_values(spec, values)` (a harness's own counter rule).
template <typename M, typename SendValues>
void send_message(const M& msg, SendValues&& send_values) {
  const proto::MessageSpec* spec =
      proto::find_spec(proto::MessageTraits<M>::kKind, proto::MessageTraits<M>::instance(msg));
  if (spec == nullptr) {
    return;
  }
  proto::SignalValues v{};
  proto::MessageTraits<M>::to_values(msg, v);
  send_values(*spec, v);
}

/// One healthy, mutually consistent sample of every sensor stamped `st` and the simulator's and
/// topside's heartbeats (operational), through `send(msg)`.
template <typename Send>
void send_healthy(Send&& send, std::uint16_t st) {
  send(proto::Ahrs{true, st, 0.1, 0.0});
  send(proto::AhrsMotion{true, st, {0.0, 0.0, 0.0}});
  send(proto::PressureDepth{true, st, 1.0});
  send(proto::DvlVelocity{true, st, 0.0, 0.0, 0.0});
  send(proto::PositionFix{true, st, 0.0, 0.0});
  for (const auto node : {proto::NodeId::kSimulator, proto::NodeId::kTopside}) {
    proto::Heartbeat hb;
    hb.node_id = static_cast<std::uint8_t>(node);
    hb.state = proto::NodeState::kOperational;
    send(hb);
  }
}

}  // namespace auv::fuzz

#define AUV_FUZZ_CHECK(cond)                        \
  do {                                              \
    if (!(cond)) {                                  \
      ::auv::fuzz::fail(#cond, __FILE__, __LINE__); \
    }                                               \
  } while (false)
