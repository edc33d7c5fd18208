// Safe commands first (command_queue.hpp; docs/firmware.md, "Safe commands first") and the edges
// of the arm handshake (command_authority.hpp): a flood of Commands never starves a disarm or a
// hold, in plain and in authenticated mode; a challenge does not outlive a new time base or a
// refused confirm; the refusal counters never go down across a time base.
#include <gtest/gtest.h>

#include <cstdint>

#include "auv/firmware/core/command_queue.hpp"
#include "auv/firmware/report/loop_events.hpp"
#include "auv/protocol/authority.hpp"
#include "loop_harness.hpp"

namespace {

using auv::firmware::CommandQueue;
using auv::firmware::FirmwareConfig;
using auv::firmware::kMaxQueuedCommands;
using auv::firmware::Mode;
using auv::firmware::QueuePush;
using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
namespace proto = auv::proto;
namespace auth = auv::proto::auth;
using proto::CommandCode;
using proto::CommandOutcome;

proto::Command cmd(CommandCode c) {
  return proto::Command{c, 0, 0, 0, 0};
}

// ---- The queue's rules ----------------------------------------------------------------------

// The flood: 40 holds with the disarm as the 21st. The holds collapse, the disarm is
// queued after the first hold, and nothing is dropped.
TEST(CommandQueue, HoldFloodCollapsesAndKeepsTheDisarm) {
  CommandQueue q;
  for (int i = 0; i < 40; ++i) {
    (void)q.push(cmd(i == 20 ? CommandCode::kDisarm : CommandCode::kHold));
  }
  ASSERT_EQ(q.size(), 3U);
  EXPECT_EQ(q[0].command, CommandCode::kHold);
  EXPECT_EQ(q[1].command, CommandCode::kDisarm);
  EXPECT_EQ(q[2].command, CommandCode::kHold);
  EXPECT_EQ(q.counters().overflow, 0U);
  EXPECT_EQ(q.counters().collapsed, 37U);
}

// Any number of other commands leaves the reserved slot to a safe command that comes after them.
TEST(CommandQueue, OtherCommandsNeverTakeTheReservedSlot) {
  CommandQueue q;
  for (int i = 0; i < 40; ++i) {
    (void)q.push(cmd(i == 20 ? CommandCode::kDisarm : CommandCode::kStartTrajectory));
  }
  ASSERT_EQ(q.size(), kMaxQueuedCommands);
  EXPECT_EQ(q[q.size() - 1].command, CommandCode::kDisarm);
  EXPECT_EQ(q.counters().overflow, 40U - kMaxQueuedCommands);
}

// A full queue ending in a hold takes a later disarm in the hold's place; a later hold does not
// displace a disarm.
TEST(CommandQueue, ASaferCommandSupersedesTheNewestOnAFullQueue) {
  CommandQueue q;
  for (std::size_t i = 0; i + 2 < kMaxQueuedCommands; ++i) {
    EXPECT_EQ(q.push(cmd(i % 2 == 0 ? CommandCode::kSelectController : CommandCode::kHold)),
              QueuePush::kQueued);
  }
  EXPECT_EQ(q.push(cmd(CommandCode::kArm)), QueuePush::kQueued);  // the slot before the reserved
  EXPECT_EQ(q.push(cmd(CommandCode::kArm)), QueuePush::kOverflow);
  EXPECT_EQ(q.push(cmd(CommandCode::kHold)), QueuePush::kQueued);  // the reserved slot
  EXPECT_EQ(q.push(cmd(CommandCode::kDisarm)), QueuePush::kSuperseded);
  EXPECT_EQ(q.push(cmd(CommandCode::kHold)), QueuePush::kCollapsed);
  ASSERT_EQ(q.size(), kMaxQueuedCommands);
  EXPECT_EQ(q[q.size() - 1].command, CommandCode::kDisarm);
  q.clear();
  EXPECT_EQ(q.size(), 0U);
}

// ---- Through the loop -----------------------------------------------------------------------

void warm_up(LoopBench& b) {
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
}

void arm_and_track(LoopBench& b) {
  warm_up(b);
  ASSERT_TRUE(b.arm());
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.loop().last().mode, Mode::kArmed);
  b.send_command(CommandCode::kStartTrajectory);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_TRUE(b.loop().last().tracking);
}

// The attack from docs/protocol.md, "Threat model and limits": every step 40 valid holds, the
// operator's disarm the 21st. The disarm is processed in the very step it arrived in.
TEST(CommandFlood, DisarmInAHoldFloodIsProcessedTheSameStep) {
  LoopBench b(default_config());
  arm_and_track(b);
  for (int step = 0; step < 3; ++step) {
    for (int i = 0; i < 40; ++i) {
      b.send_command(step == 1 && i == 20 ? CommandCode::kDisarm : CommandCode::kHold);
    }
    ASSERT_TRUE(b.healthy_step());
    EXPECT_EQ(b.loop().last().mode, step == 0 ? Mode::kArmed : Mode::kDisarmed) << step;
  }
  EXPECT_FALSE(b.any_thrust());
  EXPECT_EQ(b.loop().authority().counters().disarms_honoured, 1U);
  EXPECT_EQ(b.loop().counters().queue_overflows, 0U);
}

// A flood of commands that are not safe (start trajectory) with a disarm in the middle, and then
// with a hold at the end: both are processed, after the flood.
TEST(CommandFlood, OtherCommandsCannotStarveDisarmOrHold) {
  LoopBench b(default_config());
  arm_and_track(b);
  for (int i = 0; i < 40; ++i) {
    b.send_command(i == 39 ? CommandCode::kHold : CommandCode::kStartTrajectory);
  }
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_FALSE(b.loop().last().tracking);  // the hold came last and was processed last
  EXPECT_GT(b.loop().counters().queue_overflows, 0U);
  for (int i = 0; i < 60; ++i) {
    b.send_command(i == 20 ? CommandCode::kDisarm : CommandCode::kStartTrajectory);
  }
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
}

// A forged frame on the Command ID can make the operator's next counter a repeat: the safe
// commands are taken all the same (counted), the others stay refused as duplicates.
TEST(CommandFlood, SafeCommandIsTakenDespiteARepeatedCounter) {
  LoopBench b(default_config());
  arm_and_track(b);
  b.send_raw(proto::encode(cmd(CommandCode::kSelectController), 5).frame);  // forged, counter 5
  b.send_raw(proto::encode(cmd(CommandCode::kStartTrajectory), 5).frame);   // repeat: refused
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().authority().counters().duplicates, 1U);
  EXPECT_EQ(b.loop().safe_counter_bypass(), 0U);
  b.send_raw(proto::encode(cmd(CommandCode::kHold), 5).frame);  // the operator's, counter 5
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().authority().counters().duplicates, 2U);
  EXPECT_EQ(b.loop().safe_counter_bypass(), 1U);
  EXPECT_FALSE(b.loop().last().tracking);
  b.send_raw(proto::encode(cmd(CommandCode::kDisarm), 5).frame);  // and again
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_EQ(b.loop().safe_counter_bypass(), 2U);
}

auth::Key test_key() {
  return *auth::parse_key_hex("00112233445566778899aabbccddeeff");
}

FirmwareConfig keyed_config() {
  FirmwareConfig cfg = default_config();
  cfg.authority.authenticated = true;
  cfg.authority.key = test_key();
  return cfg;
}

proto::Command sealed(CommandCode code, std::uint32_t fv, std::uint32_t nonce = 0) {
  const std::uint16_t id = proto::data_id(*proto::find_spec(proto::MessageKind::kCommand, 0));
  proto::Command c{code, 0, 0, 0, static_cast<std::uint16_t>(fv % auth::kFreshnessModulo)};
  c.auth = auth::command_mac(test_key(), id, static_cast<std::uint8_t>(code), 0, 0, fv, nonce);
  return c;
}

std::uint32_t now_ms(const LoopBench& b) {
  return static_cast<std::uint32_t>(b.now_ns() / 1'000'000);
}

void keyed_arm_and_track(LoopBench& b) {
  b.set_sync_key(test_key());
  warm_up(b);
  b.send(sealed(CommandCode::kArm, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.last_reply().outcome, CommandOutcome::kChallenge);
  b.send(sealed(CommandCode::kArmConfirm, now_ms(b), b.last_reply().nonce));
  ASSERT_TRUE(b.healthy_step());
  b.send(sealed(CommandCode::kStartTrajectory, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  ASSERT_TRUE(b.loop().last().tracking);
}

// The same flood in authenticated mode, with forged (unsealed) holds and the operator's sealed
// disarm as the 21st; and a flood of forged starts with an unsealed disarm in it.
TEST(CommandFlood, DisarmInAFloodIsProcessedInMacMode) {
  LoopBench b(keyed_config());
  keyed_arm_and_track(b);
  for (int i = 0; i < 40; ++i) {
    b.send(i == 20 ? sealed(CommandCode::kDisarm, now_ms(b)) : cmd(CommandCode::kHold));
  }
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_FALSE(b.any_thrust());

  LoopBench c(keyed_config());
  keyed_arm_and_track(c);
  for (int i = 0; i < 40; ++i) {
    c.send(cmd(i == 30 ? CommandCode::kDisarm : CommandCode::kStartTrajectory));
  }
  ASSERT_TRUE(c.healthy_step());
  EXPECT_EQ(c.loop().last().mode, Mode::kDisarmed);
  EXPECT_GT(c.loop().authority().counters().safe_unauthenticated, 0U);
}

// ---- Authority edges --------------------------------------------------------------------------

// A challenge belongs to its time line: after a Sync re-anchor (a new time base, here 60 s
// later) the confirm finds no challenge, even within the validity counted on the new time line.
TEST(CommandAuthorityEdges, NewTimeBaseClosesTheChallenge) {
  LoopBench b(default_config());
  warm_up(b);
  b.send_command(CommandCode::kArm);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.last_reply().outcome, CommandOutcome::kChallenge);
  const std::uint32_t nonce = b.last_reply().nonce;
  ASSERT_TRUE(b.loop().authority().challenge_open());
  // The new time line starts 600 ms ahead (beyond the lost-Sync tolerance), so the confirm
  // below comes 850 ms after the challenge on the firmware's clock: inside its 1 s validity.
  const auv::firmware::TimeNs base_ns = b.now_ns() + 600'000'000;
  b.set_now_ns(base_ns);
  for (std::uint32_t k = 0; k < auv::firmware::kSyncReanchorCount; ++k) {
    b.send_sensors();
    b.send_heartbeat();
    (void)b.step();
  }
  EXPECT_EQ(b.loop().counters().sync_reanchors, 1U);
  EXPECT_FALSE(b.loop().authority().challenge_open());
  EXPECT_EQ(b.loop().authority().counters().challenges_cancelled, 1U);
  b.clear_reply();
  b.send(proto::Command{CommandCode::kArmConfirm, 0, 0, nonce, 0});
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kNoChallenge);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
}

// Single use in authenticated mode: a confirm refused for its stale freshness spends the
// challenge, so the same nonce sealed afresh finds none.
TEST(CommandAuthorityEdges, StaleConfirmSpendsTheChallengeInMacMode) {
  LoopBench b(keyed_config());
  b.set_sync_key(test_key());
  warm_up(b);
  b.send(sealed(CommandCode::kArm, now_ms(b)));
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.last_reply().outcome, CommandOutcome::kChallenge);
  const std::uint32_t nonce = b.last_reply().nonce;
  b.send(sealed(CommandCode::kArmConfirm, now_ms(b) - 1500, nonce));  // outside the window
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kStaleFreshness);
  EXPECT_FALSE(b.loop().authority().challenge_open());
  b.send(sealed(CommandCode::kArmConfirm, now_ms(b), nonce));
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kNoChallenge);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
}

// A refused arm request (here: a required sensor is missing) closes the challenge opened before.
TEST(CommandAuthorityEdges, RefusedArmRequestClosesTheOpenChallenge) {
  LoopBench b(default_config());
  warm_up(b);
  b.send_command(CommandCode::kArm);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_TRUE(b.loop().authority().challenge_open());
  for (int i = 0; i < 4; ++i) {  // no sensors for 200 ms: the AHRS times out
    b.send_heartbeat();
    (void)b.step();
  }
  b.clear_reply();
  b.send_command(CommandCode::kArm);
  b.send_heartbeat();
  ASSERT_TRUE(b.step());
  ASSERT_TRUE(b.reply_seen());
  EXPECT_EQ(b.last_reply().outcome, CommandOutcome::kRefusedUnhealthy);
  EXPECT_FALSE(b.loop().authority().challenge_open());
}

// ---- Counters across a time base ----------------------------------------------------------

// Samples refused as too old in one time base, then a new time base: the refusal summaries never
// report a negative delta (it printed sample_too_old 4294967295), and the sensor counters run on.
TEST(RejectCounters, NeverGoDownAcrossATimeBase) {
  LoopBench b(default_config());
  warm_up(b);
  for (int i = 0; i < 30; ++i) {
    const auto old_ms = static_cast<std::uint16_t>((now_ms(b) - 2000U) % 16384U);
    b.send(proto::Ahrs{true, old_ms, 0.1, 0.0});
    b.send(proto::PressureDepth{true, old_ms, 1.0});
    ASSERT_TRUE(b.healthy_step());
  }
  const auto too_old = [&] {
    std::uint64_t n = 0;
    for (std::size_t i = 0; i < auv::firmware::kSensorCount; ++i) {
      n += b.loop().front_end().counters(static_cast<auv::firmware::SensorId>(i)).rejected_too_old;
    }
    return n;
  };
  const std::uint64_t before = too_old();
  ASSERT_GT(before, 0U);
  b.set_now_ns(b.now_ns() + 600'000'000'000);  // 10 min on: a restarted simulator
  for (int i = 0; i < 60; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    (void)b.step();
  }
  ASSERT_EQ(b.loop().counters().sync_reanchors, 1U);
  EXPECT_GE(too_old(), before);
  auv::firmware::LoopEvent e;
  int summaries = 0;
  while (b.loop().events().try_pop(e)) {
    if (e.kind != auv::firmware::LoopEventKind::kRejectSummary) {
      continue;
    }
    ++summaries;
    for (const std::uint32_t n : e.counts) {
      EXPECT_LT(n, 100000U);
    }
  }
  EXPECT_GT(summaries, 0);
}

}  // namespace
