// Command authority primitives: a keyed PRF for truncated MACs (SipHash-2-4), the MAC layouts of
// the authenticated Command and Sync frames and a seeded nonce generator (its seed comes from the
// OS through hal::random_u64(), auv/hal/random.hpp).
// docs/protocol.md, "Command authority" states the protocol and the threat model.
//
//   siphash24(key, bytes)        SipHash-2-4 (Aumasson, Bernstein 2012), 64-bit output; checked
//                                against the reference vectors in
//                                tests/protocol/authority_test.cpp.
//   command_mac / sync_mac       the 24-bit truncated MAC (SecOC profile-1 style: 24-bit MAC over
//                                data ID, payload and the full freshness value).
//   NonceGenerator               splitmix64, seeded once: nonces for the arm challenge.
//
// Real-time safety: everything is allocation-free, exception-free and O(message length); no I/O.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace auv::proto::auth {

/// A 128-bit key, bytes in the order they are written in hex (k0 = bytes 0..7 little-endian).
using Key = std::array<std::uint8_t, 16>;

/// SipHash-2-4 of `data` under `key` (the reference algorithm, 64-bit output).
std::uint64_t siphash24(const Key& key, std::span<const std::uint8_t> data);

/// Bits of the truncated MAC carried in a frame.
inline constexpr unsigned kMacBits = 24;
inline constexpr std::uint32_t kMacMask = (1U << kMacBits) - 1U;
/// Bits of the freshness value carried in an authenticated Command (its low bits).
inline constexpr unsigned kFreshnessBits = 12;
inline constexpr std::uint32_t kFreshnessModulo = 1U << kFreshnessBits;
/// Bits of the arm-challenge nonce (CommandReply.nonce, Command.auth in plain mode).
inline constexpr unsigned kNonceBits = 24;
inline constexpr std::uint32_t kNonceMask = (1U << kNonceBits) - 1U;

/// The MAC of an authenticated Command: low 24 bits of SipHash-2-4 over the 12 bytes
///   data_id (2, LE) | command | controller | trajectory | freshness (4, LE) | nonce (3, LE)
/// where freshness is the full 32-bit freshness value (firmware time in ms) and nonce is the
/// challenge's nonce for arm_confirm, 0 for every other command.
std::uint32_t command_mac(const Key& key, std::uint16_t data_id, std::uint8_t command,
                          std::uint8_t controller, std::uint8_t trajectory, std::uint32_t freshness,
                          std::uint32_t nonce);

/// The MAC a SyncAuth frame carries for the Sync it follows: low 24 bits of SipHash-2-4 over
///   data_id of Sync (2, LE) | step_index (4, LE) | sim_time_ms (4, LE)
/// (sim_time is the freshness value: the firmware requires it to increase).
std::uint32_t sync_mac(const Key& key, std::uint16_t sync_data_id, std::uint32_t step_index,
                       std::uint32_t sim_time_ms);

/// The full freshness value nearest to `reference` whose low kFreshnessBits bits are `low`
/// (modulo 2^32): what a receiver rebuilds from an authenticated Command's freshness signal.
constexpr std::uint32_t nearest_freshness(std::uint32_t reference, std::uint32_t low) {
  const std::uint32_t mask = kFreshnessModulo - 1U;
  std::uint32_t candidate = (reference & ~mask) | (low & mask);
  const auto diff = static_cast<std::int32_t>(candidate - reference);
  if (diff > static_cast<std::int32_t>(kFreshnessModulo / 2)) {
    candidate -= kFreshnessModulo;
  } else if (diff < -static_cast<std::int32_t>(kFreshnessModulo / 2)) {
    candidate += kFreshnessModulo;
  }
  return candidate;
}

/// splitmix64 (Steele, Lea, Flood 2014): a seeded 64-bit generator. Not a CSPRNG; the nonces it
/// draws are unpredictable only as long as the seed is (the OS seed, not a fixed one).
class NonceGenerator {
 public:
  explicit NonceGenerator(std::uint64_t seed = 0) : state_(seed) {}
  std::uint64_t next_u64() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31U);
  }
  /// A nonce of kNonceBits, never 0 (0 is what a frame without a nonce carries).
  std::uint32_t next_nonce() {
    for (;;) {
      const auto n = static_cast<std::uint32_t>(next_u64() & kNonceMask);
      if (n != 0) {
        return n;
      }
    }
  }

 private:
  std::uint64_t state_;
};

/// A key written as 32 hex digits (either case, nothing else). nullopt for anything else.
std::optional<Key> parse_key_hex(std::string_view hex);

}  // namespace auv::proto::auth
