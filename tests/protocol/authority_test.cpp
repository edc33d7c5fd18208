// hal/authority.hpp: SipHash-2-4 against the reference vectors, the truncated MACs, the freshness
// reconstruction, the nonce generator, the key parser and the Command link's counter rule.
#include "auv/protocol/authority.hpp"

#include <gtest/gtest.h>

#include <set>

#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"

namespace {

using namespace auv;
using namespace auv::proto::auth;

// The 64 SipHash-2-4 reference outputs (vectors.h of the reference implementation, as u64 read
// little-endian): key 00 01 .. 0f, message 00 01 .. (n-1) for n = 0..63.
constexpr std::array<std::uint64_t, 64> kVectors{
    0x726fdb47dd0e0e31ULL, 0x74f839c593dc67fdULL, 0x0d6c8009d9a94f5aULL, 0x85676696d7fb7e2dULL,
    0xcf2794e0277187b7ULL, 0x18765564cd99a68dULL, 0xcbc9466e58fee3ceULL, 0xab0200f58b01d137ULL,
    0x93f5f5799a932462ULL, 0x9e0082df0ba9e4b0ULL, 0x7a5dbbc594ddb9f3ULL, 0xf4b32f46226bada7ULL,
    0x751e8fbc860ee5fbULL, 0x14ea5627c0843d90ULL, 0xf723ca908e7af2eeULL, 0xa129ca6149be45e5ULL,
    0x3f2acc7f57c29bdbULL, 0x699ae9f52cbe4794ULL, 0x4bc1b3f0968dd39cULL, 0xbb6dc91da77961bdULL,
    0xbed65cf21aa2ee98ULL, 0xd0f2cbb02e3b67c7ULL, 0x93536795e3a33e88ULL, 0xa80c038ccd5ccec8ULL,
    0xb8ad50c6f649af94ULL, 0xbce192de8a85b8eaULL, 0x17d835b85bbb15f3ULL, 0x2f2e6163076bcfadULL,
    0xde4daaaca71dc9a5ULL, 0xa6a2506687956571ULL, 0xad87a3535c49ef28ULL, 0x32d892fad841c342ULL,
    0x7127512f72f27cceULL, 0xa7f32346f95978e3ULL, 0x12e0b01abb051238ULL, 0x15e034d40fa197aeULL,
    0x314dffbe0815a3b4ULL, 0x027990f029623981ULL, 0xcadcd4e59ef40c4dULL, 0x9abfd8766a33735cULL,
    0x0e3ea96b5304a7d0ULL, 0xad0c42d6fc585992ULL, 0x187306c89bc215a9ULL, 0xd4a60abcf3792b95ULL,
    0xf935451de4f21df2ULL, 0xa9538f0419755787ULL, 0xdb9acddff56ca510ULL, 0xd06c98cd5c0975ebULL,
    0xe612a3cb9ecba951ULL, 0xc766e62cfcadaf96ULL, 0xee64435a9752fe72ULL, 0xa192d576b245165aULL,
    0x0a8787bf8ecb74b2ULL, 0x81b3e73d20b49b6fULL, 0x7fa8220ba3b2eceaULL, 0x245731c13ca42499ULL,
    0xb78dbfaf3a8d83bdULL, 0xea1ad565322a1a0bULL, 0x60e61c23a3795013ULL, 0x6606d7e446282b93ULL,
    0x6ca4ecb15c5f91e1ULL, 0x9f626da15c9625f3ULL, 0xe51b38608ef25f57ULL, 0x958a324ceb064572ULL,
};

Key reference_key() {
  Key k{};
  for (std::size_t i = 0; i < k.size(); ++i) {
    k[i] = static_cast<std::uint8_t>(i);
  }
  return k;
}

TEST(SipHash24, MatchesTheReferenceVectors) {
  const Key key = reference_key();
  std::array<std::uint8_t, 64> msg{};
  for (std::size_t i = 0; i < msg.size(); ++i) {
    msg[i] = static_cast<std::uint8_t>(i);
  }
  for (std::size_t n = 0; n < kVectors.size(); ++n) {
    EXPECT_EQ(siphash24(key, std::span<const std::uint8_t>(msg.data(), n)), kVectors[n]) << n;
  }
}

TEST(Mac, CommandMacIsTheTruncatedSipHashOfItsLayout) {
  const Key key = reference_key();
  // data_id 0x0820 | command 6 | controller 0 | trajectory 0 | freshness 0x12345678 | nonce
  const std::array<std::uint8_t, 12> m{0x20, 0x08, 6,    0,    0,    0x78,
                                       0x56, 0x34, 0x12, 0xCC, 0xBB, 0xAA};
  EXPECT_EQ(command_mac(key, 0x0820, 6, 0, 0, 0x12345678U, 0xAABBCCU),
            static_cast<std::uint32_t>(siphash24(key, m) & kMacMask));
  const std::array<std::uint8_t, 10> s{0x10, 0x08, 5, 0, 0, 0, 0xE8, 0x03, 0, 0};
  EXPECT_EQ(sync_mac(key, 0x0810, 5, 1000),
            static_cast<std::uint32_t>(siphash24(key, s) & kMacMask));
}

TEST(Mac, EveryFlippedInputBitChangesTheMac) {
  // Each of the MAC input's fields, one bit at a time: no flip leaves the 24-bit MAC unchanged
  // (a forgery by bit-flipping has to guess 24 bits).
  const Key key = reference_key();
  const std::uint32_t base = command_mac(key, 0x0820, 1, 2, 3, 0x00ABCDEFU, 0);
  for (unsigned b = 0; b < 32; ++b) {
    EXPECT_NE(command_mac(key, 0x0820, 1, 2, 3, 0x00ABCDEFU ^ (1U << b), 0), base) << b;
  }
  for (unsigned b = 0; b < 24; ++b) {
    EXPECT_NE(command_mac(key, 0x0820, 1, 2, 3, 0x00ABCDEFU, 1U << b), base) << b;
  }
  for (unsigned b = 0; b < 8; ++b) {
    const auto f = static_cast<std::uint8_t>(1U << b);
    EXPECT_NE(command_mac(key, 0x0820, static_cast<std::uint8_t>(1 ^ f), 2, 3, 0x00ABCDEFU, 0),
              base);
    EXPECT_NE(command_mac(key, 0x0820, 1, static_cast<std::uint8_t>(2 ^ f), 3, 0x00ABCDEFU, 0),
              base);
  }
  Key other = key;
  other[15] ^= 1U;
  EXPECT_NE(command_mac(other, 0x0820, 1, 2, 3, 0x00ABCDEFU, 0), base);
}

TEST(Freshness, NearestValueWithTheLowBits) {
  EXPECT_EQ(nearest_freshness(10000, 10000 % 4096), 10000U);
  EXPECT_EQ(nearest_freshness(10000, (10000 + 2000) % 4096), 12000U);
  EXPECT_EQ(nearest_freshness(10000, (10000 - 2000) % 4096), 8000U);
  // Across the 2^32 wrap.
  EXPECT_EQ(nearest_freshness(5, (0xFFFFFFFFU - 10U) & 0xFFFU), 0xFFFFFFFFU - 10U);
  EXPECT_EQ(nearest_freshness(0xFFFFFFF0U, 20), 20U);
}

TEST(Nonces, SeededGeneratorIsDeterministicNeverZeroAndSpread) {
  NonceGenerator a(42);
  NonceGenerator b(42);
  NonceGenerator c(43);
  std::set<std::uint32_t> seen;
  bool differs = false;
  for (int i = 0; i < 10000; ++i) {
    const std::uint32_t n = a.next_nonce();
    EXPECT_EQ(n, b.next_nonce());
    differs = differs || n != c.next_nonce();
    EXPECT_NE(n, 0U);
    EXPECT_LE(n, kNonceMask);
    seen.insert(n);
  }
  EXPECT_TRUE(differs);
  EXPECT_GT(seen.size(), 9990U);  // 10^4 draws of 24 bits: a few collisions at most
}

TEST(Keys, HexParsing) {
  const auto k = parse_key_hex("000102030405060708090a0B0c0D0e0F");
  ASSERT_TRUE(k.has_value());
  EXPECT_EQ(*k, reference_key());
  EXPECT_FALSE(parse_key_hex("").has_value());
  EXPECT_FALSE(parse_key_hex("000102030405060708090a0b0c0d0e0").has_value());
  EXPECT_FALSE(parse_key_hex("000102030405060708090a0b0c0d0e0f0").has_value());
  EXPECT_FALSE(parse_key_hex("000102030405060708090a0b0c0d0e0g").has_value());
}

TEST(CommandLink, OnlyARepeatedCounterIsRefused) {
  // A stray Command with counter +6 is accepted, and so is the legitimate sender's next frame
  // (+1 from its own last, -5 from the stray's): no "restart the sequence" drop. A repeat of the
  // last counter is a duplicate. Other links keep the window.
  proto::LinkReceiver rx(proto::LinkReceiverConfig{8, true});
  const auto cmd = [](std::uint8_t counter) {
    return proto::encode(proto::Command{proto::CommandCode::kHold, 0, 0, 0, 0}, counter).frame;
  };
  EXPECT_TRUE(rx.accept(cmd(3)).ok());
  EXPECT_TRUE(rx.accept(cmd(9)).ok());  // stray, +6
  EXPECT_TRUE(rx.accept(cmd(4)).ok());  // legitimate, +1 on its own sequence
  EXPECT_EQ(rx.accept(cmd(4)).reason, proto::RejectReason::kRepeatedCounter);
  EXPECT_TRUE(rx.accept(cmd(0)).ok());  // a restarted sender
  EXPECT_EQ(rx.lost_frames(), 0U);
  EXPECT_EQ(rx.rejected(proto::RejectReason::kRepeatedCounter), 1U);
  EXPECT_EQ(rx.rejected(proto::RejectReason::kSkippedCounter), 0U);
  // Sync keeps the window rule.
  const auto sync = [](std::uint8_t counter) {
    return proto::encode(proto::Sync{1, 2}, counter).frame;
  };
  EXPECT_TRUE(rx.accept(sync(0)).ok());
  EXPECT_EQ(rx.accept(sync(12)).reason, proto::RejectReason::kSkippedCounter);
}

TEST(Protocol, NewFramesRoundTrip) {
  const proto::Command c{proto::CommandCode::kArmConfirm, 0, 0, 0xABCDEFU, 0x123U};
  const auto dc = proto::decode<proto::Command>(proto::encode(c, 1).frame);
  ASSERT_TRUE(dc.ok());
  EXPECT_EQ(dc.msg, c);
  const proto::CommandReply r{proto::CommandCode::kArm, proto::CommandOutcome::kChallenge, 5,
                              0x00FEDCBAU, 1000};
  const auto dr = proto::decode<proto::CommandReply>(proto::encode(r, 2).frame);
  ASSERT_TRUE(dr.ok());
  EXPECT_EQ(dr.msg, r);
  const proto::SyncAuth a{0x00123456U, 0xBEEF};
  const auto da = proto::decode<proto::SyncAuth>(proto::encode(a, 3).frame);
  ASSERT_TRUE(da.ok());
  EXPECT_EQ(da.msg, a);
  EXPECT_EQ(proto::to_string(proto::CommandOutcome::kWrongNonce), "wrong_nonce");
}

}  // namespace
