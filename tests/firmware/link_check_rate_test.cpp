// How often a random frame passes the link check (docs/protocol.md, "Residual rate of the link
// check"): random frames through the receive codec (CRC-8, the rolling-counter rule, the signal
// ranges) and, for Commands, through the command authority in plain and in authenticated mode.
// The tests print the measured fractions and the residual rates per hour they imply at the bus's
// real load, and fail when a fraction leaves the band the check's design predicts.
//
//   build/default/tests/firmware/auv_firmware_unit_tests --gtest_filter='LinkCheckRate.*'
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/command_authority.hpp"
#include "auv/firmware/core/command_queue.hpp"
#include "auv/protocol/authority.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"

namespace {

namespace proto = auv::proto;
namespace auth = auv::proto::auth;
using auv::proto::CanFrame;

/// The bus's real load: the sample log's 373 frames/s plus TimeSync (2/s) and LoopTiming (1/s)
/// (docs/protocol.md, "Bus load"); and a full 500 kbit/s bus of 135-bit frames.
constexpr double kRealLoadFramesPerS = 376.0;
constexpr double kFullBusFramesPerS = 500'000.0 / 135.0;

CanFrame random_frame(std::mt19937_64& rng, std::uint32_t id) {
  CanFrame f{};
  f.id = id;
  f.len = proto::kFrameLength;
  const std::uint64_t bits = rng();
  for (std::size_t i = 0; i < f.data.size(); ++i) {
    f.data[i] = static_cast<std::uint8_t>(bits >> (8U * i));
  }
  return f;
}

struct Tally {
  std::uint64_t frames = 0;
  std::uint64_t crc_ok = 0;       ///< passed the CRC (and the ID and length)
  std::uint64_t reserved_ok = 0;  ///< and every reserved bit is 0
  std::uint64_t counter_ok = 0;   ///< and the rolling-counter rule
  std::uint64_t accepted = 0;     ///< and every signal's range: the message reaches the firmware
};

Tally flood_id(std::uint32_t id, std::uint64_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  // The firmware's receiver configuration (CanAdapter: counter gaps up to kMaxCounterDelta).
  proto::LinkReceiver rx(proto::LinkReceiverConfig{auv::firmware::kMaxCounterDelta, true});
  Tally t;
  for (std::uint64_t i = 0; i < n; ++i) {
    const proto::AnyDecoded d = rx.accept(random_frame(rng, id));
    ++t.frames;
    const bool crc = d.reason == proto::RejectReason::kNone ||
                     d.reason == proto::RejectReason::kRepeatedCounter ||
                     d.reason == proto::RejectReason::kSkippedCounter ||
                     d.reason == proto::RejectReason::kOutOfRange ||
                     d.reason == proto::RejectReason::kReservedBits;
    t.crc_ok += crc ? 1U : 0U;
    t.reserved_ok += crc && d.reason != proto::RejectReason::kReservedBits ? 1U : 0U;
    t.counter_ok +=
        d.reason == proto::RejectReason::kNone || d.reason == proto::RejectReason::kOutOfRange ? 1U
                                                                                               : 0U;
    t.accepted += d.ok() ? 1U : 0U;
  }
  return t;
}

double per_hour(double fraction, double frames_per_s) {
  return fraction * frames_per_s * 3600.0;
}

// Random 8-byte frames on each ID that can move the vehicle (Sync, Command, the setpoints) and on
// the sensor and ESC IDs: about 1/256 pass the CRC-8; the reserved bits keep 2^-k of those (k
// reserved bits: docs/protocol.md, "Reserved bits"); the counter rule keeps half or more of what
// is left (a window of 8 of 16 values and the stray rules; the Command link only refuses a
// repeat: 15/16), the ranges some more.
TEST(LinkCheckRate, RandomPayloadPassesTheCrcOnceIn256) {
  constexpr std::uint64_t kFrames = 1U << 21U;
  struct Row {
    const char* name;
    std::uint32_t id;
    int reserved_bits;
  };
  const std::array<Row, 7> rows{{{"Sync", 0x010, 0},
                                 {"Command", 0x020, 0},
                                 {"ThrusterSetpoints0", 0x100, 3},
                                 {"Ahrs", 0x200, 5},
                                 {"PressureDepth", 0x210, 13},
                                 {"DvlVelocity", 0x220, 1},
                                 {"ThrusterTelemetry0", 0x300, 15}}};
  std::printf("%-19s %10s %10s %10s %10s %12s %14s %14s\n", "message", "crc_ok", "reserved_ok",
              "counter_ok", "accepted", "1/accepted", "per_h@376/s", "per_h@3704/s");
  std::uint64_t seed = 1;
  for (const Row& r : rows) {
    const Tally t = flood_id(r.id, kFrames, seed++);
    const auto frac = [&](std::uint64_t n) {
      return static_cast<double>(n) / static_cast<double>(t.frames);
    };
    const double acc = frac(t.accepted);
    std::printf("%-19s %10.3e %10.3e %10.3e %10.3e %12.0f %14.0f %14.0f\n", r.name, frac(t.crc_ok),
                frac(t.reserved_ok), frac(t.counter_ok), acc, acc > 0 ? 1.0 / acc : 0.0,
                per_hour(acc, kRealLoadFramesPerS), per_hour(acc, kFullBusFramesPerS));
    // 2^21 frames: about 8192 CRC passes, a 1-sigma spread of about 1.1 %.
    EXPECT_NEAR(frac(t.crc_ok) * 256.0, 1.0, 0.06) << r.name;
    const double reserved_share =
        static_cast<double>(t.reserved_ok) / static_cast<double>(t.crc_ok);
    const double expected_share = std::ldexp(1.0, -r.reserved_bits);
    if (r.reserved_bits >= 10) {
      // About 8192 / 2^k: at most a few frames.
      EXPECT_LE(t.reserved_ok, 10U) << r.name;
      continue;
    }
    // At least 256 frames left: within 5 sigma of the binomial share.
    const double sigma =
        std::sqrt(expected_share * (1.0 - expected_share) / static_cast<double>(t.crc_ok));
    EXPECT_NEAR(reserved_share, expected_share, 5.0 * sigma + 1e-12) << r.name;
    const double counter_share =
        static_cast<double>(t.counter_ok) / static_cast<double>(t.reserved_ok);
    if (r.id == 0x020) {
      EXPECT_NEAR(counter_share, 15.0 / 16.0, 0.05) << r.name;
    } else {
      // The window keeps 8 of 16 values; the stray rules (a refused frame never moves the
      // sequence, the next counter of the frame before a stray is accepted) let more of a stream
      // with no genuine sender through: measured 0.57 to 0.68, more on IDs whose many
      // out-of-range frames the counter stage does not judge (the range refuses them).
      EXPECT_GE(counter_share, 0.5) << r.name;
      EXPECT_LE(counter_share, 0.95) << r.name;
    }
  }
}

// Random frames on every standard ID with every length (a babbling node): what reaches the
// firmware as a message at all.
TEST(LinkCheckRate, RandomFramesOnEveryIdRarelyReachTheFirmware) {
  constexpr std::uint64_t kFrames = 1U << 22U;
  std::mt19937_64 rng(7);
  proto::LinkReceiver rx(proto::LinkReceiverConfig{auv::firmware::kMaxCounterDelta, true});
  std::uint64_t accepted = 0;
  std::uint64_t known_full = 0;
  for (std::uint64_t i = 0; i < kFrames; ++i) {
    CanFrame f = random_frame(rng, static_cast<std::uint32_t>(rng() & auv::hal::kMaxStandardId));
    f.len = static_cast<std::uint8_t>(rng() % 9U);
    known_full += proto::find_spec(f.id) != nullptr && f.len == proto::kFrameLength ? 1U : 0U;
    accepted += rx.accept(f).ok() ? 1U : 0U;
  }
  const double acc = static_cast<double>(accepted) / static_cast<double>(kFrames);
  std::printf(
      "every ID, every length: %llu of %llu frames accepted (%.3e, 1 in %.0f); %.0f per "
      "hour at 376 frames/s\n",
      static_cast<unsigned long long>(accepted), static_cast<unsigned long long>(kFrames), acc,
      acc > 0 ? 1.0 / acc : 0.0, per_hour(acc, kRealLoadFramesPerS));
  // Of the frames with a known ID and 8 bytes at most 1/256 pass (the counter and ranges take
  // more); an ID or length the protocol does not know never does.
  EXPECT_LE(static_cast<double>(accepted), 1.2 * static_cast<double>(known_full) / 256.0);
  EXPECT_GT(accepted, 0U);
}

// Random Commands that passed the link (any field value in range) through the authority: in
// plain mode every code reaches the command logic; in authenticated mode only the safe ones do
// (honoured by design), every other needs its 24-bit MAC: none of 2^20 passes.
TEST(LinkCheckRate, AuthenticatedModeRefusesRandomCommandsButTheSafeOnes) {
  constexpr std::uint64_t kCommands = 1U << 20U;
  auv::firmware::AuthorityConfig cfg;
  cfg.nonce_seed = 5;
  cfg.authenticated = true;
  cfg.key = *auth::parse_key_hex("00112233445566778899aabbccddeeff");
  auv::firmware::CommandAuthority keyed(cfg);
  std::mt19937_64 rng(11);
  std::uint64_t safe = 0;
  std::uint64_t other_admitted = 0;
  const auv::firmware::TimeNs now_ns = 10'000'000'000;
  for (std::uint64_t i = 0; i < kCommands; ++i) {
    proto::Command c;
    c.command = static_cast<proto::CommandCode>(1U + rng() % proto::kCommandCodeCount);
    c.controller = static_cast<std::uint8_t>(rng() % 6U);
    c.trajectory_id = static_cast<std::uint8_t>(rng());
    c.auth = static_cast<std::uint32_t>(rng() & auth::kMacMask);
    c.freshness = static_cast<std::uint16_t>(rng() % auth::kFreshnessModulo);
    if (c.command == proto::CommandCode::kArmConfirm) {
      (void)keyed.open_challenge(now_ns);  // every random confirm finds a challenge open
    }
    const auv::firmware::AdmitResult r = keyed.admit(c, now_ns);
    const bool is_safe = auv::firmware::safety_rank(c.command) > 0;
    safe += is_safe ? 1U : 0U;
    other_admitted += !is_safe && r.action != auv::firmware::Admission::kRefuse ? 1U : 0U;
  }
  std::printf(
      "authenticated mode: %llu random non-safe Commands admitted of %llu (safe ones "
      "honoured: %llu)\n",
      static_cast<unsigned long long>(other_admitted),
      static_cast<unsigned long long>(kCommands - safe), static_cast<unsigned long long>(safe));
  EXPECT_EQ(other_admitted, 0U);
  EXPECT_EQ(keyed.counters().safe_unauthenticated, safe);
}

}  // namespace
