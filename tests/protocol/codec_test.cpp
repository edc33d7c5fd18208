// Black-box tests of the wire codec: every message round-trips, and every malformed frame is
// refused with the right reason.
#include "auv/protocol/codec.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <numbers>
#include <random>

#include "auv/protocol/crc8.hpp"

namespace {
using namespace auv;
using namespace auv::proto;

constexpr std::array<std::uint8_t, 9> kCheckInput{'1', '2', '3', '4', '5', '6', '7', '8', '9'};

// The codec is usable at compile time: a DVL frame encodes and decodes in a constant expression.
constexpr DvlVelocity kDvl{true, 1234, 0.5, -0.25, 0.1};
static_assert(decode<DvlVelocity>(encode(kDvl, 5).frame).ok());
static_assert(decode<DvlVelocity>(encode(kDvl, 5).frame).msg.sample_time_ms == 1234);
static_assert(decode<DvlVelocity>(encode(kDvl, 5).frame).counter == 5);
static_assert(crc8_j1850(kCheckInput) == 0x4B);

// Recompute byte 0 after a test edits the payload, so only the intended check can fire.
void reseal(CanFrame& f) {
  const MessageSpec* spec = find_spec(f.id);
  ASSERT_NE(spec, nullptr);
  f.data[0] = compute_crc(*spec, f);
}

TEST(Crc8, MatchesSaeJ1850CheckValue) {
  // The catalogued check value of CRC-8/SAE-J1850 pins polynomial, init and final XOR.
  EXPECT_EQ(crc8_j1850(kCheckInput), 0x4B);
  EXPECT_EQ(crc8_j1850(std::span<const std::uint8_t>{}), 0x00);
}

TEST(ProtocolTables, IdsAreUniqueStandardAndPriorityOrdered) {
  // SYNC and commands outrank setpoints, which outrank sensors, which outrank telemetry.
  EXPECT_LT(find_spec(MessageKind::kSync, 0)->id, find_spec(MessageKind::kCommand, 0)->id);
  EXPECT_LT(find_spec(MessageKind::kCommand, 0)->id,
            find_spec(MessageKind::kThrusterSetpoints, 0)->id);
  EXPECT_LT(find_spec(MessageKind::kThrusterSetpoints, 1)->id,
            find_spec(MessageKind::kAhrs, 0)->id);
  EXPECT_LT(find_spec(MessageKind::kPositionFix, 0)->id,
            find_spec(MessageKind::kThrusterTelemetry, 0)->id);
  EXPECT_LT(find_spec(MessageKind::kControllerFaults, 0)->id,
            find_spec(MessageKind::kHeartbeat, 0)->id);
  EXPECT_TRUE(tables_are_consistent());
}

TEST(ProtocolTables, EveryKindHasASpec) {
  // No message kind is left without a CAN ID.
  for (std::uint8_t k = 0; k < static_cast<std::uint8_t>(MessageKind::kCount); ++k) {
    EXPECT_NE(find_spec(static_cast<MessageKind>(k), 0), nullptr) << k;
  }
}

template <typename M>
M round_trip(const M& m, std::uint8_t counter = 3) {
  const Encoded e = encode(m, counter);
  EXPECT_EQ(e.status, EncodeStatus::kOk);
  EXPECT_EQ(e.frame.len, 8);
  const DecodeResult<M> d = decode<M>(e.frame);
  EXPECT_EQ(d.reason, RejectReason::kNone);
  EXPECT_EQ(d.counter, counter % 16);
  return d.msg;
}

TEST(Codec, SyncRoundTrips) {
  // Step index and simulated time survive exactly.
  const Sync m{123456, 4000000000U};
  EXPECT_EQ(round_trip(m), m);
}

TEST(Codec, CommandRoundTrips) {
  // Commands, controller ids and trajectory ids survive exactly.
  const Command m{CommandCode::kSelectController, 2, 17};
  EXPECT_EQ(round_trip(m), m);
}

TEST(Codec, ThrusterSetpointsRoundTripWithinHalfLsbForAllGroups) {
  // Thrust is quantised to 0.1 N; the group picks ID 0x100, 0x101 or 0x102.
  for (std::uint8_t g = 0; g < kSetpointGroups; ++g) {
    const ThrusterSetpoints m{g, true, {12.34, -2999.9, g == 2 ? 0.0 : 450.26}};
    const ThrusterSetpoints r = round_trip(m);
    EXPECT_EQ(encode(m, 0).frame.id, 0x100U + g);
    EXPECT_EQ(r.group, g);
    EXPECT_TRUE(r.armed);
    for (std::size_t i = 0; i < kThrustersPerSetpointFrame; ++i) {
      EXPECT_NEAR(r.thrust_n[i], m.thrust_n[i], 0.05) << i;
    }
  }
}

TEST(Codec, LastSetpointGroupCarriesTwoThrusters) {
  // Group 2 has thrusters 6 and 7 only: its third slot is not sent.
  const auto r =
      decode<ThrusterSetpoints>(encode(ThrusterSetpoints{2, true, {1.0, 2.0, 3.0}}, 0).frame);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r.msg.thrust_n[1], 2.0);
  EXPECT_DOUBLE_EQ(r.msg.thrust_n[2], 0.0);
}

TEST(Codec, SensorMessagesRoundTripWithinHalfLsb) {
  // Each sensor keeps its validity, sample time and values to within half a unit of resolution.
  const Ahrs a = round_trip(Ahrs{true, 16000, 3.0, -1.234});
  EXPECT_TRUE(a.valid);
  EXPECT_EQ(a.sample_time_ms, 16000);
  EXPECT_NEAR(a.heading_rad, 3.0, 0.00005);
  EXPECT_NEAR(a.yaw_rate_rad_s, -1.234, 0.00025);
  const PressureDepth p = round_trip(PressureDepth{true, 7, 123.4567});
  EXPECT_NEAR(p.depth_m, 123.4567, 0.0005);
  const DvlVelocity d = round_trip(DvlVelocity{false, 99, 1.001, -2.003, 0.0});
  EXPECT_FALSE(d.bottom_lock);
  EXPECT_NEAR(d.u_m_s, 1.001, 0.001);
  EXPECT_NEAR(d.v_m_s, -2.003, 0.001);
  const PositionFix x = round_trip(PositionFix{true, 1, -1000.004, 1310.7});
  EXPECT_NEAR(x.x_m, -1000.004, 0.005);
  EXPECT_NEAR(x.y_m, 1310.7, 0.005);
}

TEST(Codec, TelemetryAndHeartbeatRoundTrip) {
  // Controller telemetry and node heartbeats keep their fields; the instance picks the ID.
  const ThrusterTelemetry t = round_trip(ThrusterTelemetry{5, true, -20.5, 3.21, 0x05});
  EXPECT_EQ(t.thruster, 5);
  EXPECT_EQ(encode(t, 0).frame.id, 0x305U);
  EXPECT_NEAR(t.current_a, 3.21, 0.005);
  EXPECT_EQ(t.fault_flags, 0x05);
  const ControllerStatus s{VehicleMode::kTracking, 2, 4, 1048575, 812};
  EXPECT_EQ(round_trip(s), s);
  const ControllerSigma sg = round_trip(ControllerSigma{{0.1, -0.2, 4.0, -4.0}});
  EXPECT_NEAR(sg.sigma[3], -4.0, 0.0005);
  const ControllerError er = round_trip(ControllerError{{0.001, -0.002, 1.5, 3.1}});
  EXPECT_NEAR(er.error[3], 3.1, 0.0005);
  const ControllerFaults f{3, 65535, 12, 200, 15, 0x9};
  EXPECT_EQ(round_trip(f), f);
  const Heartbeat h{4, NodeState::kDegraded, 16777215, Health::kWarning, 7, 255};
  EXPECT_EQ(round_trip(h), h);
  EXPECT_EQ(encode(h, 0).frame.id, 0x704U);
}

TEST(Codec, HeadingIsWrappedIntoZeroToTwoPi) {
  // A heading of -0.5 rad is sent as 2 pi - 0.5, the same direction.
  const Ahrs a = round_trip(Ahrs{true, 0, -0.5, 0.0});
  EXPECT_NEAR(a.heading_rad, 2.0 * std::numbers::pi - 0.5, 0.0001);
  const Ahrs b = round_trip(Ahrs{true, 0, 7.0, 0.0});
  EXPECT_NEAR(b.heading_rad, 7.0 - 2.0 * std::numbers::pi, 0.0001);
}

TEST(Codec, SampleTimeIsSentModulo16384) {
  // The sample time carries the low 14 bits of bus time.
  const PressureDepth p = round_trip(PressureDepth{true, 16384 + 5, 1.0});
  EXPECT_EQ(p.sample_time_ms, 5);
}

TEST(Codec, EncodeSaturatesOutOfRangeValuesAndSaysSo) {
  // 3200 N is beyond the 3000 N range: sent as 3000 N and reported as clamped.
  const Encoded e = encode(ThrusterSetpoints{0, true, {3200.0, -5000.0, 0.0}}, 0);
  EXPECT_EQ(e.status, EncodeStatus::kClamped);
  const auto d = decode<ThrusterSetpoints>(e.frame);
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d.msg.thrust_n[0], 3000.0);
  EXPECT_DOUBLE_EQ(d.msg.thrust_n[1], -3000.0);
}

TEST(Codec, EncodeRefusesNonFiniteValues) {
  // A NaN depth must never reach the wire: the frame comes back empty.
  const Encoded e = encode(PressureDepth{true, 0, std::nan("")}, 0);
  EXPECT_EQ(e.status, EncodeStatus::kNotFinite);
  EXPECT_EQ(e.frame.len, 0);
  EXPECT_EQ(encode(DvlVelocity{true, 0, INFINITY, 0.0, 0.0}, 0).status, EncodeStatus::kNotFinite);
}

TEST(Codec, EncodeRefusesInstancesWithoutAnId) {
  // Setpoint group 3, thruster 8 and node 9 do not exist.
  EXPECT_EQ(encode(ThrusterSetpoints{3, false, {}}, 0).status, EncodeStatus::kBadInstance);
  EXPECT_EQ(encode(ThrusterTelemetry{8, false, 0, 0, 0}, 0).status, EncodeStatus::kBadInstance);
  EXPECT_EQ(encode(Heartbeat{9, NodeState::kBooting, 0, Health::kOk, 0, 0}, 0).status,
            EncodeStatus::kBadInstance);
}

TEST(Codec, CounterUsesLowFourBits) {
  // Counter 17 is sent as 1, in the low nibble of byte 1.
  const Encoded e = encode(Sync{1, 2}, 17);
  EXPECT_EQ(e.frame.data[1] & 0x0F, 1);
  EXPECT_EQ(decode<Sync>(e.frame).counter, 1);
}

TEST(Decode, RejectsWrongLength) {
  // Only DLC 8 is valid, shorter or longer.
  CanFrame f = encode(Sync{1, 2}, 0).frame;
  f.len = 7;
  EXPECT_EQ(decode_any(f).reason, RejectReason::kWrongLength);
  f.len = 0;
  EXPECT_EQ(decode_any(f).reason, RejectReason::kWrongLength);
}

TEST(Decode, RejectsAnySingleBitFlip) {
  // Every single-bit corruption of the 8 bytes is caught by the CRC.
  const CanFrame good = encode(DvlVelocity{true, 500, 0.3, 0.2, 0.1}, 9).frame;
  for (std::size_t bit = 0; bit < 64; ++bit) {
    CanFrame f = good;
    f.data[bit / 8] = static_cast<std::uint8_t>(f.data[bit / 8] ^ (1U << (bit % 8)));
    EXPECT_EQ(decode_any(f).reason, RejectReason::kBadCrc) << bit;
  }
}

TEST(Decode, DataIdBindsAFrameToItsId) {
  // An AHRS payload replayed on the pressure ID fails the CRC: the data ID differs.
  CanFrame f = encode(Ahrs{true, 1, 1.0, 0.0}, 0).frame;
  f.id = find_spec(MessageKind::kPressureDepth, 0)->id;
  EXPECT_EQ(decode_any(f).reason, RejectReason::kBadCrc);
}

TEST(Decode, RejectsUnknownIdsAndUnsupportedFrames) {
  // IDs outside the protocol, extended, remote and error frames are refused.
  CanFrame f = encode(Sync{1, 2}, 0).frame;
  f.id = 0x555;
  EXPECT_EQ(decode_any(f).reason, RejectReason::kUnknownId);
  f = encode(Sync{1, 2}, 0).frame;
  f.extended = true;
  EXPECT_EQ(decode_any(f).reason, RejectReason::kUnsupportedFrame);
  f.extended = false;
  f.rtr = true;
  EXPECT_EQ(decode_any(f).reason, RejectReason::kUnsupportedFrame);
}

TEST(Decode, TypedDecodeOfAnotherKindIsUnknownId) {
  // Asking for a DVL message from a Sync frame is refused, not misread.
  EXPECT_EQ(decode<DvlVelocity>(encode(Sync{1, 2}, 0).frame).reason, RejectReason::kUnknownId);
}

TEST(Decode, RejectsOutOfRangeRawValuesWithAValidCrc) {
  // A mode of 7 (only 0..4 exist) with a correct CRC is refused as out of range.
  CanFrame f = encode(ControllerStatus{VehicleMode::kTracking, 1, 0, 5, 100}, 0).frame;
  f.data[1] = static_cast<std::uint8_t>((f.data[1] & 0x0F) | (7U << 4U));
  reseal(f);
  EXPECT_EQ(decode_any(f).reason, RejectReason::kOutOfRange);
  // A heading raw value above 2 pi.
  CanFrame a = encode(Ahrs{true, 1, 0.0, 0.0}, 0).frame;
  std::uint64_t bits = 0;
  for (std::size_t i = 0; i < 8; ++i) {
    bits |= static_cast<std::uint64_t>(a.data[i]) << (8 * i);
  }
  bits |= std::uint64_t{0xFFFF} << 27;
  for (std::size_t i = 0; i < 8; ++i) {
    a.data[i] = static_cast<std::uint8_t>(bits >> (8 * i));
  }
  reseal(a);
  EXPECT_EQ(decode_any(a).reason, RejectReason::kOutOfRange);
}

TEST(Decode, AnyDecodeGivesTheTypedMessage) {
  // decode_any returns the variant alternative of the frame's kind.
  const AnyDecoded d =
      decode_any(encode(Heartbeat{1, NodeState::kOperational, 42, Health::kOk, 0, 0}, 2).frame);
  ASSERT_TRUE(d.ok());
  ASSERT_TRUE(std::holds_alternative<Heartbeat>(d.msg));
  EXPECT_EQ(std::get<Heartbeat>(d.msg).uptime_s, 42U);
  EXPECT_EQ(d.spec->name, "HeartbeatSimulator");
}

TEST(Codec, SampleAgeIsBusTimeMinusSampleTimeAcrossTheWrap) {
  // A sample taken at bus time 16380 ms, seen at 16390 ms (sent as sample time 16380), is 10 ms
  // old.
  EXPECT_EQ(sample_age_ms(16390, 16380), 10);
  // Sampled at 16383 + 5 ms (sent as 4), seen at 16400 ms: 12 ms old although 4 < 16400 mod 16384.
  EXPECT_EQ(sample_age_ms(16400, 4), 12);
  EXPECT_EQ(sample_age_ms(100000, static_cast<std::uint16_t>(100000 % 16384)), 0);
}

TEST(TxCounters, AdvancePerIdOnlyForFramesThatCameOut) {
  // Each ID counts on its own; a NaN message is refused and does not consume a counter.
  TxCounters tx;
  EXPECT_EQ(decode<Sync>(tx.encode(Sync{1, 0}).frame).counter, 0);
  EXPECT_EQ(decode<Sync>(tx.encode(Sync{2, 0}).frame).counter, 1);
  EXPECT_EQ(decode<PressureDepth>(tx.encode(PressureDepth{true, 0, 1.0}).frame).counter, 0);
  EXPECT_EQ(tx.encode(PressureDepth{true, 0, std::nan("")}).status, EncodeStatus::kNotFinite);
  EXPECT_EQ(decode<PressureDepth>(tx.encode(PressureDepth{true, 0, 2.0}).frame).counter, 1);
  for (int i = 0; i < 14; ++i) {
    tx.encode(Sync{0, 0});
  }
  EXPECT_EQ(tx.next(0x010), 0);  // 16 frames: wrapped
}

TEST(Codec, HeadingJustBelowTwoPiIsSentAsZero) {
  // 2 pi - 1e-6 would round to raw 62832 (2 pi): it is the same direction as 0 and sent as 0.
  const Ahrs a = round_trip(Ahrs{true, 0, 2.0 * std::numbers::pi - 1e-6, 0.0});
  EXPECT_DOUBLE_EQ(a.heading_rad, 0.0);
}

// The reserved bits of the sensor and ESC frames, counted from the DBC by hand (docs/protocol.md,
// "Messages": the bits no signal lists).
TEST(Decode, ReservedBitsAreTheBitsNoSignalUses) {
  const auto reserved = [](std::uint32_t id) {
    const MessageSpec* spec = find_spec(id);
    return spec == nullptr ? -1 : std::popcount(~used_bits(*spec));
  };
  EXPECT_EQ(reserved(0x200), 5);   // Ahrs
  EXPECT_EQ(reserved(0x201), 1);   // AhrsMotion
  EXPECT_EQ(reserved(0x210), 13);  // PressureDepth
  EXPECT_EQ(reserved(0x220), 1);   // DvlVelocity
  EXPECT_EQ(reserved(0x230), 1);   // PositionFix
  for (std::uint32_t id = 0x300; id < 0x308; ++id) {
    EXPECT_EQ(reserved(id), 15) << id;  // ThrusterTelemetry0..7
  }
  EXPECT_EQ(reserved(0x010), 0);  // Sync: all 64 bits
}

// A sealed frame (correct CRC) with one reserved bit set is refused as kReservedBits, whichever
// bit it is; the same frame with the bit clear decodes.
TEST(Decode, ASealedFrameWithAReservedBitSetIsRefused) {
  const CanFrame clean = encode(PressureDepth{true, 100, 1.25}, 3).frame;
  ASSERT_TRUE(decode_any(clean).ok());
  const MessageSpec* spec = find_spec(clean.id);
  ASSERT_NE(spec, nullptr);
  const std::uint64_t reserved = ~used_bits(*spec);
  int refused = 0;
  for (unsigned bit = 0; bit < 64; ++bit) {
    if ((reserved >> bit & 1U) == 0) {
      continue;
    }
    CanFrame f = clean;
    f.data[bit / 8] = static_cast<std::uint8_t>(f.data[bit / 8] | (1U << (bit % 8)));
    f.data[0] = compute_crc(*spec, f);
    EXPECT_EQ(decode_any(f).reason, RejectReason::kReservedBits) << bit;
    ++refused;
  }
  EXPECT_EQ(refused, 13);
}

TEST(Decode, RandomFramesAreRefusedOrDecodeToTheirCanonicalEncoding) {
  // 200000 random frames on protocol IDs, half of them with a correct CRC: each one is either
  // refused with a reason or decodes to a message whose encoding reproduces the frame's signal
  // bits exactly (nothing is misread). Only out_of_range may refuse a correctly sealed frame.
  std::mt19937_64 rng(20261212);
  std::size_t accepted = 0;
  for (int n = 0; n < 200000; ++n) {
    const MessageSpec& spec = kMessages[static_cast<std::size_t>(rng() % kMessages.size())];
    CanFrame f{};
    f.id = spec.id;
    f.len = 8;
    // Three in four with their reserved bits clear, as a sender of this protocol sends them.
    const std::uint64_t bits = (n % 4) == 3 ? rng() : rng() & used_bits(spec);
    for (std::size_t i = 0; i < 8; ++i) {
      f.data[i] = static_cast<std::uint8_t>(bits >> (8 * i));
    }
    const bool sealed = (n % 2) == 0;
    const bool reserved_set = (bits & ~used_bits(spec)) != 0;
    if (sealed) {
      f.data[0] = compute_crc(spec, f);
    }
    const AnyDecoded d = decode_any(f);
    if (!d.ok()) {
      // An unsealed frame fails its CRC, except for the 1 in 256 whose CRC matches by chance.
      // A sealed frame with a reserved bit set is refused for it, before its values.
      EXPECT_TRUE((sealed && reserved_set) ? d.reason == RejectReason::kReservedBits
                                           : (d.reason == RejectReason::kOutOfRange ||
                                              d.reason == RejectReason::kReservedBits ||
                                              (!sealed && d.reason == RejectReason::kBadCrc)))
          << spec.name << " " << to_string(d.reason);
      continue;
    }
    ++accepted;
    const Encoded again = std::visit(
        [&](const auto& m) -> Encoded {
          if constexpr (std::is_same_v<std::decay_t<decltype(m)>, std::monostate>) {
            return {};
          } else {
            return encode(m, d.counter);
          }
        },
        d.msg);
    ASSERT_EQ(again.status, EncodeStatus::kOk) << spec.name;
    std::uint64_t orig = 0;
    std::uint64_t re = 0;
    for (std::size_t i = 1; i < 8; ++i) {
      orig |= static_cast<std::uint64_t>(f.data[i]) << (8 * i);
      re |= static_cast<std::uint64_t>(again.frame.data[i]) << (8 * i);
    }
    ASSERT_EQ(orig, re) << spec.name;  // no reserved bit set: the whole payload
  }
  // Accidental CRC matches on unsealed frames are 1 in 256; most sealed frames are in range.
  EXPECT_GT(accepted, 10000U);
}

}  // namespace

// ControllerError's ends are range markers: an error past the range is sent as the end itself
// and read back as a marker; an in-range error never reaches an end, so it is never mistaken
// for a clipped one (the bench's 8 m jump read -4.096 m, unmarked).
TEST(Codec, TrackingErrorsPastTheRangeAreSentAsRangeMarkers) {
  namespace proto = auv::proto;
  const proto::SignalSpec& s = proto::tables::kControllerError[0];
  EXPECT_EQ(proto::with_range_marker(s, 8.0), s.max);
  EXPECT_EQ(proto::with_range_marker(s, -23.0), s.min);
  EXPECT_EQ(proto::with_range_marker(s, 1.234), 1.234);
  EXPECT_DOUBLE_EQ(proto::with_range_marker(s, 4.0946), s.max - s.factor);
  EXPECT_DOUBLE_EQ(proto::with_range_marker(s, -4.0957), s.min + s.factor);
  for (const double e : {-23.0, -4.2, -4.0957, -1.0, 0.0, 2.5, 4.0946, 4.2, 8.0}) {
    proto::ControllerError m;
    m.error.fill(proto::with_range_marker(s, e));
    const proto::Encoded enc = proto::encode(m, 0);
    ASSERT_EQ(enc.status, proto::EncodeStatus::kOk) << e;
    const auto dec = proto::decode<proto::ControllerError>(enc.frame);
    ASSERT_TRUE(dec.ok());
    EXPECT_EQ(proto::is_range_marker(s, dec.msg.error[0]), e <= s.min || e >= s.max) << e;
  }
}
