// Command authority through the firmware loop (command_authority.hpp; docs/protocol.md, "Command
// authority"): the arm handshake, the safe commands, the Command link's counter rule, and the
// authenticated mode's MACs and freshness on Command and Sync. Fault-matrix rows "stray
// commands" and "replayed arm".
#include <gtest/gtest.h>

#include "auv/protocol/authority.hpp"
#include "loop_harness.hpp"

namespace {

using auv::firmware::CommandAuthority;
using auv::firmware::FirmwareConfig;
using auv::firmware::Mode;
using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
namespace proto = auv::proto;
namespace auth = auv::proto::auth;
using proto::CommandCode;
using proto::CommandOutcome;

std::uint64_t outcome_count(LoopBench& b, CommandOutcome o) {
  return b.loop().authority().counters().outcomes[static_cast<std::size_t>(o)];
}

/// Healthy steps until the loop may arm.
void warm_up(LoopBench& b) {
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
}

/// Arm request, one healthy step; the challenge's nonce (0 if none came).
std::uint32_t request(LoopBench& b) {
  b.clear_reply();
  b.send_command(CommandCode::kArm);
  EXPECT_TRUE(b.healthy_step());
  if (!b.reply_seen() || b.last_reply().outcome != CommandOutcome::kChallenge) {
    return 0;
  }
  EXPECT_EQ(b.last_reply().command, CommandCode::kArm);
  EXPECT_EQ(b.last_reply().validity_ms, 1000);
  return b.last_reply().nonce;
}

/// Plain arm confirm with `nonce`, one healthy step; the reply's outcome.
CommandOutcome confirm(LoopBench& b, std::uint32_t nonce) {
  b.clear_reply();
  b.send(proto::Command{CommandCode::kArmConfirm, 0, 0, nonce, 0});
  EXPECT_TRUE(b.healthy_step());
  EXPECT_TRUE(b.reply_seen());
  return b.last_reply().outcome;
}

// A stray (or replayed) arm request alone never arms: the firmware only answers with a challenge.
TEST(CommandAuthority, ArmRequestAloneNeverArms) {
  LoopBench b(default_config());
  warm_up(b);
  const std::uint32_t nonce = request(b);
  EXPECT_NE(nonce, 0U);
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(b.healthy_step());
    EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
    EXPECT_FALSE(b.setpoints(0).armed);
  }
  b.send_command(CommandCode::kArm);  // a second request, e.g. the same frame replayed
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kChallenge);
  EXPECT_NE(b.last_reply().nonce, nonce);
  EXPECT_EQ(b.loop().authority().counters().challenges_issued, 2U);
  EXPECT_EQ(b.loop().authority().counters().challenges_superseded, 1U);
  EXPECT_EQ(outcome_count(b, CommandOutcome::kChallenge), 2U);
  EXPECT_EQ(outcome_count(b, CommandOutcome::kAccepted), 0U);
}

// The handshake arms; the nonce is single-use: the same confirm again finds no challenge.
TEST(CommandAuthority, ConfirmWithTheNonceArmsOnce) {
  LoopBench b(default_config());
  warm_up(b);
  const std::uint32_t nonce = request(b);
  EXPECT_EQ(confirm(b, nonce), CommandOutcome::kAccepted);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_TRUE(b.setpoints(0).armed);
  EXPECT_EQ(confirm(b, nonce), CommandOutcome::kNoChallenge);
  EXPECT_EQ(outcome_count(b, CommandOutcome::kNoChallenge), 1U);
}

// A replayed confirm carrying an old nonce is refused, cancels the new challenge, and arms
// nothing; the legitimate confirm after it then finds no challenge (the topside asks again).
TEST(CommandAuthority, ReplayedConfirmWithAnOldNonceIsRefused) {
  LoopBench b(default_config());
  warm_up(b);
  const std::uint32_t old_nonce = request(b);
  ASSERT_EQ(confirm(b, old_nonce), CommandOutcome::kAccepted);
  b.send_command(CommandCode::kDisarm);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.loop().last().mode, Mode::kDisarmed);
  const std::uint32_t new_nonce = request(b);
  ASSERT_NE(new_nonce, old_nonce);
  EXPECT_EQ(confirm(b, old_nonce), CommandOutcome::kWrongNonce);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_EQ(confirm(b, new_nonce), CommandOutcome::kNoChallenge);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_FALSE(b.setpoints(0).armed);
  EXPECT_EQ(outcome_count(b, CommandOutcome::kWrongNonce), 1U);
  // A fresh request and its own nonce arm again.
  EXPECT_EQ(confirm(b, request(b)), CommandOutcome::kAccepted);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
}

// A confirm without any nonce (auth 0) never matches: nonces are never 0.
TEST(CommandAuthority, ConfirmWithoutNonceIsWrong) {
  LoopBench b(default_config());
  warm_up(b);
  ASSERT_NE(request(b), 0U);
  EXPECT_EQ(confirm(b, 0), CommandOutcome::kWrongNonce);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
}

// After the validity (1000 ms = 20 periods) the challenge has expired.
TEST(CommandAuthority, ExpiredChallengeIsRefused) {
  LoopBench b(default_config());
  warm_up(b);
  const std::uint32_t nonce = request(b);
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(confirm(b, nonce), CommandOutcome::kExpired);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_EQ(outcome_count(b, CommandOutcome::kExpired), 1U);
  // Within the validity it is not: 19 periods after the request's step.
  const std::uint32_t again = request(b);
  for (int i = 0; i < 18; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(confirm(b, again), CommandOutcome::kAccepted);
}

// An arm request while unhealthy is refused with its cause; no challenge is opened.
TEST(CommandAuthority, ArmRequestWhileUnhealthyIsRefusedWithTheCause) {
  LoopBench b(default_config());
  b.send_heartbeat();
  b.send_command(CommandCode::kArm);
  ASSERT_TRUE(b.step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kRefusedUnhealthy);
  EXPECT_NE(b.last_reply().causes & auv::firmware::kCauseSensor, 0);
  EXPECT_FALSE(b.loop().authority().challenge_open());
  EXPECT_EQ(b.loop().modes().counters().commands_rejected, 1U);
}

// Disarm is honoured from anyone, whatever its counter, and cancels an open challenge.
TEST(CommandAuthority, DisarmIsAlwaysHonouredAndCancelsTheChallenge) {
  LoopBench b(default_config());
  warm_up(b);
  ASSERT_TRUE(b.arm());
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.loop().last().mode, Mode::kArmed);
  // A stray disarm with counter +6 on the Command link.
  b.send_raw(proto::encode(proto::Command{CommandCode::kDisarm, 0, 0, 0, 0}, 8).frame);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_EQ(b.loop().authority().counters().disarms_honoured, 1U);
  const std::uint32_t nonce = request(b);
  b.send_command(CommandCode::kDisarm);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_FALSE(b.loop().authority().challenge_open());
  EXPECT_EQ(confirm(b, nonce), CommandOutcome::kNoChallenge);
  EXPECT_EQ(b.loop().authority().counters().disarms_honoured, 2U);
}

// The fault from the issue: a stray disarm with counter +6, then the legitimate topside's next
// arm (its own counter +1) is accepted, not refused as a counter jump.
TEST(CommandAuthority, LegitimateCommandAfterAStrayFrameIsAccepted) {
  LoopBench b(default_config());
  warm_up(b);
  b.send_raw(proto::encode(proto::Command{CommandCode::kHold, 0, 0, 0, 0}, 0).frame);
  ASSERT_TRUE(b.healthy_step());  // topside's counter 0 (hold while disarmed: wrong mode)
  b.send_raw(proto::encode(proto::Command{CommandCode::kDisarm, 0, 0, 0, 0}, 6).frame);
  ASSERT_TRUE(b.healthy_step());  // stray, +6
  b.clear_reply();
  b.send_raw(proto::encode(proto::Command{CommandCode::kArm, 0, 0, 0, 0}, 1).frame);
  ASSERT_TRUE(b.healthy_step());  // legitimate, +1
  ASSERT_TRUE(b.reply_seen());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kChallenge);
  b.send_raw(
      proto::encode(proto::Command{CommandCode::kArmConfirm, 0, 0, b.last_reply().nonce, 0}, 2)
          .frame);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kSkippedCounter), 0U);
}

// A repeat of the last Command counter is a duplicate: refused and counted, nothing applied
// (a safe command is the exception: command_flood_test.cpp).
TEST(CommandAuthority, DuplicateCounterIsRefused) {
  LoopBench b(default_config());
  warm_up(b);
  ASSERT_TRUE(b.arm());
  ASSERT_TRUE(b.healthy_step());
  const auv::proto::CanFrame start =
      proto::encode(proto::Command{CommandCode::kStartTrajectory, 0, 0, 0, 0}, 9).frame;
  const auv::proto::CanFrame hold =
      proto::encode(proto::Command{CommandCode::kHold, 0, 0, 0, 0}, 10).frame;
  b.send_raw(start);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_TRUE(b.loop().last().tracking);
  b.send_raw(hold);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_FALSE(b.loop().last().tracking);
  const std::uint64_t replies = b.reply_frames();
  b.send_raw(start);  // counter 9 after 10: not a repeat, accepted
  b.send_raw(start);  // repeat of 9
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.reply_frames(), replies + 1);  // no reply to the duplicate
  EXPECT_EQ(b.loop().authority().counters().duplicates, 1U);
  EXPECT_EQ(b.loop().safe_counter_bypass(), 0U);
}

// A Command flood gets at most kMaxRepliesPerStep replies per step (counted beyond).
TEST(CommandAuthority, RepliesAreBoundedPerStep) {
  LoopBench b(default_config());
  warm_up(b);
  const std::uint64_t before = b.reply_frames();
  for (int i = 0; i < 10; ++i) {
    b.send_command(CommandCode::kStartTrajectory);  // not a safe command: none collapses
  }
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.reply_frames() - before, CommandAuthority::kMaxRepliesPerStep);
  EXPECT_EQ(b.loop().authority().counters().replies_suppressed,
            10U - CommandAuthority::kMaxRepliesPerStep);
  EXPECT_EQ(outcome_count(b, CommandOutcome::kRefusedWrongMode), 10U);
}

// A fixed seed gives the same challenges run after run (bench replay); the OS seed does not.
TEST(CommandAuthority, FixedSeedMakesChallengesReproducible) {
  FirmwareConfig cfg = default_config();
  cfg.authority.nonce_seed = 12345;
  LoopBench a(cfg);
  LoopBench c(cfg);
  warm_up(a);
  warm_up(c);
  EXPECT_EQ(request(a), request(c));
  EXPECT_EQ(a.loop().authority().seed_source(), auv::firmware::SeedSource::kFixed);
  LoopBench os(default_config());
  EXPECT_EQ(os.loop().authority().seed_source(), auv::firmware::SeedSource::kOs);
}

// ---- Authenticated mode ---------------------------------------------------------------------

auth::Key test_key() {
  return *auth::parse_key_hex("00112233445566778899aabbccddeeff");
}

FirmwareConfig keyed_config() {
  FirmwareConfig cfg = default_config();
  cfg.authority.authenticated = true;
  cfg.authority.key = test_key();
  return cfg;
}

/// A Command sealed under `key` with freshness `fv` (and, for a confirm, over `nonce`).
proto::Command sealed(const auth::Key& key, CommandCode code, std::uint32_t fv,
                      std::uint32_t nonce = 0) {
  const std::uint16_t id = proto::data_id(*proto::find_spec(proto::MessageKind::kCommand, 0));
  proto::Command c{code, 0, 0, 0, static_cast<std::uint16_t>(fv % auth::kFreshnessModulo)};
  c.auth = auth::command_mac(key, id, static_cast<std::uint8_t>(code), 0, 0, fv, nonce);
  return c;
}

std::uint32_t now_ms(const LoopBench& b) {
  return static_cast<std::uint32_t>(b.now_ns() / 1'000'000);
}

TEST(CommandAuthorityMac, SealedHandshakeArmsAndPlainFramesAreRefused) {
  LoopBench b(keyed_config());
  b.set_sync_key(test_key());
  warm_up(b);
  EXPECT_EQ(b.loop().counters().steps, 3U);
  // Plain arm request: bad MAC.
  b.clear_reply();
  b.send_command(CommandCode::kArm);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kBadMac);
  // Sealed request and confirm (the MAC covers the nonce; the nonce itself does not travel).
  b.send(sealed(test_key(), CommandCode::kArm, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.last_reply().outcome, CommandOutcome::kChallenge);
  const std::uint32_t nonce = b.last_reply().nonce;
  b.send(sealed(test_key(), CommandCode::kArmConfirm, now_ms(b), nonce));
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kAccepted);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_EQ(
      b.loop().authority().counters().outcomes[static_cast<std::size_t>(CommandOutcome::kBadMac)],
      1U);
}

TEST(CommandAuthorityMac, FlippedBitOldFreshnessAndWrongKeyAreRefused) {
  LoopBench b(keyed_config());
  b.set_sync_key(test_key());
  warm_up(b);
  // Every single-bit flip of the sealed fields (auth, freshness, command) is refused.
  const proto::Command good = sealed(test_key(), CommandCode::kArm, now_ms(b));
  int refused = 0;
  for (unsigned bit = 0; bit < 24 + 12; ++bit) {
    proto::Command bad = good;
    if (bit < 24) {
      bad.auth ^= 1U << bit;
    } else {
      bad.freshness = static_cast<std::uint16_t>(bad.freshness ^ (1U << (bit - 24)));
    }
    b.clear_reply();
    b.send(bad);
    ASSERT_TRUE(b.healthy_step());
    refused += b.last_reply().outcome == CommandOutcome::kBadMac ? 1 : 0;
    EXPECT_FALSE(b.loop().authority().challenge_open()) << bit;
  }
  EXPECT_EQ(refused, 36);
  // A frame sealed under another key.
  auth::Key other = test_key();
  other[0] ^= 0x80U;
  b.send(sealed(other, CommandCode::kArm, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kBadMac);
  // A good request, then the very same frame replayed later: stale freshness.
  const proto::Command req = sealed(test_key(), CommandCode::kArm, now_ms(b));
  b.send(req);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.last_reply().outcome, CommandOutcome::kChallenge);
  b.send(req);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kStaleFreshness);
  // Freshness outside the window (2 s old, within the 12-bit reach).
  b.send(sealed(test_key(), CommandCode::kArm, now_ms(b) - 1500));
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kStaleFreshness);
  // A confirm sealed over a wrong nonce cancels the open challenge.
  b.send(sealed(test_key(), CommandCode::kArm, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  const std::uint32_t nonce = b.last_reply().nonce;
  b.send(sealed(test_key(), CommandCode::kArmConfirm, now_ms(b), nonce ^ 1U));
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kWrongNonce);
  b.send(sealed(test_key(), CommandCode::kArmConfirm, now_ms(b), nonce));
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kNoChallenge);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
}

TEST(CommandAuthorityMac, UnsealedDisarmIsStillHonouredAndCounted) {
  LoopBench b(keyed_config());
  b.set_sync_key(test_key());
  warm_up(b);
  b.send(sealed(test_key(), CommandCode::kArm, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  b.send(sealed(test_key(), CommandCode::kArmConfirm, now_ms(b), b.last_reply().nonce));
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.loop().last().mode, Mode::kArmed);
  b.send_command(CommandCode::kDisarm);  // no MAC
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_EQ(b.loop().authority().counters().safe_unauthenticated, 1U);
  // Start while armed needs a MAC: an unsealed one is refused.
  b.send(sealed(test_key(), CommandCode::kArm, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  b.send(sealed(test_key(), CommandCode::kArmConfirm, now_ms(b), b.last_reply().nonce));
  ASSERT_TRUE(b.healthy_step());
  b.send_command(CommandCode::kStartTrajectory);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kBadMac);
  EXPECT_FALSE(b.loop().last().tracking);
}

TEST(CommandAuthorityMac, SyncNeedsItsSyncAuth) {
  LoopBench b(keyed_config());
  // No SyncAuth: no step runs.
  EXPECT_FALSE(b.healthy_step());
  EXPECT_EQ(b.loop().counters().steps, 0U);
  b.set_sync_key(test_key());
  EXPECT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().counters().steps, 1U);
  // A SyncAuth with a flipped bit, and one for an older Sync (replayed pair): no step.
  const auto sync_id = proto::data_id(*proto::find_spec(proto::MessageKind::kSync, 0));
  const proto::Sync s{100, now_ms(b)};
  b.send(s);
  b.send(proto::SyncAuth{auth::sync_mac(test_key(), sync_id, 100, s.sim_time_ms) ^ 4U,
                         static_cast<std::uint16_t>(s.sim_time_ms & 0xFFFFU)});
  EXPECT_FALSE(b.loop().poll(true).sync);
  const proto::Sync old{0, 0};
  b.send(old);
  b.send(proto::SyncAuth{auth::sync_mac(test_key(), sync_id, 0, 0), 0});
  EXPECT_FALSE(b.loop().poll(true).sync);
  const auto& c = b.loop().authority().counters();
  EXPECT_EQ(c.sync_bad_mac, 1U);
  EXPECT_EQ(c.sync_stale, 1U);
  // The Sync of the bad SyncAuth kept waiting (a forged SyncAuth never costs the genuine pair)
  // and was dropped unverified when the replayed pair's SyncAuth matched the older candidate.
  EXPECT_EQ(c.sync_unauthenticated, 2U);
  EXPECT_EQ(c.sync_authenticated, 1U);
  EXPECT_TRUE(b.healthy_step());
}

}  // namespace
