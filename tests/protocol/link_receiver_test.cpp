// LinkReceiver: the counter sequence per ID, and rejection counting by reason.
#include "auv/protocol/link_receiver.hpp"

#include <gtest/gtest.h>

namespace {
using namespace auv;
using namespace auv::proto;

CanFrame sync_frame(std::uint8_t counter) {
  return encode(Sync{counter, 0}, counter).frame;
}

TEST(LinkReceiver, AcceptsIncrementingCountersAcrossWrapAround) {
  // 40 frames with counters 0..15, 0..15, 0..7: the 15 -> 0 wrap is a step of one.
  LinkReceiver rx;
  for (int i = 0; i < 40; ++i) {
    EXPECT_TRUE(rx.accept(sync_frame(static_cast<std::uint8_t>(i % 16))).ok()) << i;
  }
  EXPECT_EQ(rx.accepted(), 40U);
  EXPECT_EQ(rx.rejected_total(), 0U);
}

TEST(LinkReceiver, RejectsARepeatedCounter) {
  // The same counter twice in a row is a repeated (stale or duplicated) frame.
  LinkReceiver rx;
  EXPECT_TRUE(rx.accept(sync_frame(15)).ok());
  EXPECT_EQ(rx.accept(sync_frame(15)).reason, RejectReason::kRepeatedCounter);
  EXPECT_TRUE(rx.accept(sync_frame(0)).ok());
  EXPECT_EQ(rx.rejected(RejectReason::kRepeatedCounter), 1U);
}

TEST(LinkReceiver, RejectsASkippedCounterThenResynchronises) {
  // A jump refuses that one frame; the next in sequence is accepted again.
  LinkReceiver rx;
  EXPECT_TRUE(rx.accept(sync_frame(14)).ok());
  EXPECT_EQ(rx.accept(sync_frame(1)).reason, RejectReason::kSkippedCounter);  // 14 -> 1: delta 3
  EXPECT_TRUE(rx.accept(sync_frame(2)).ok());
  EXPECT_EQ(rx.rejected(RejectReason::kSkippedCounter), 1U);
}

TEST(LinkReceiver, ToleratesGapsUpToMaxDeltaAndCountsLostFrames) {
  // With max delta 3, 15 -> 2 (delta 3, across the wrap) is accepted and two frames count as lost.
  LinkReceiver rx(LinkReceiverConfig{3, true});
  EXPECT_TRUE(rx.accept(sync_frame(15)).ok());
  EXPECT_TRUE(rx.accept(sync_frame(2)).ok());
  EXPECT_EQ(rx.lost_frames(), 2U);
  EXPECT_EQ(rx.accept(sync_frame(6)).reason, RejectReason::kSkippedCounter);
}

// The topside session start: a topside frame after its ID's session gap of silence starts a
// new sequence (a new console process), inside the gap the usual rules hold; other senders'
// IDs keep theirs however long the silence.
TEST(LinkReceiver, TopsideFramesAfterTheirSessionGapStartANewSequence) {
  constexpr std::int64_t kMs = 1'000'000;
  LinkReceiver rx(LinkReceiverConfig{8, true, true});
  Heartbeat hb;
  hb.node_id = static_cast<std::uint8_t>(NodeId::kTopside);
  EXPECT_TRUE(rx.accept(encode(hb, 3).frame, 0).ok());
  EXPECT_TRUE(rx.accept(encode(hb, 4).frame, 1000 * kMs).ok());
  // A new console 1.2 s + 1 ms later with its counter 0 (delta 12: refused inside the gap).
  EXPECT_TRUE(rx.accept(encode(hb, 0).frame, 2201 * kMs).ok());
  // Within the gap a jump is still refused.
  EXPECT_EQ(rx.accept(encode(hb, 12).frame, 3000 * kMs).reason, RejectReason::kSkippedCounter);
  Command cmd;
  EXPECT_TRUE(rx.accept(encode(cmd, 5).frame, 0).ok());
  EXPECT_EQ(rx.accept(encode(cmd, 5).frame, 200 * kMs).reason, RejectReason::kRepeatedCounter);
  EXPECT_TRUE(rx.accept(encode(cmd, 5).frame, 451 * kMs).ok());  // 251 ms later: a new session
  EXPECT_EQ(rx.topside_sessions(), 2U);
  // Not a topside message: a sensor silent for 10 s still continues its sequence.
  EXPECT_TRUE(rx.accept(encode(PressureDepth{true, 0, 1.0}, 2).frame, 0).ok());
  EXPECT_EQ(rx.accept(encode(PressureDepth{true, 0, 1.0}, 12).frame, 10'000 * kMs).reason,
            RejectReason::kSkippedCounter);
  // Without the option (or without a reception time) the plain rule holds.
  LinkReceiver plain(LinkReceiverConfig{8, true, false});
  EXPECT_TRUE(plain.accept(encode(cmd, 5).frame, 0).ok());
  EXPECT_EQ(plain.accept(encode(cmd, 5).frame, 10'000 * kMs).reason,
            RejectReason::kRepeatedCounter);
}

TEST(LinkReceiver, TracksCountersPerId) {
  // Interleaved IDs each keep their own sequence.
  LinkReceiver rx;
  for (std::uint8_t c = 0; c < 20; ++c) {
    EXPECT_TRUE(rx.accept(encode(Sync{c, 0}, c).frame).ok());
    EXPECT_TRUE(
        rx.accept(encode(PressureDepth{true, 0, 1.0}, static_cast<std::uint8_t>(c + 7)).frame)
            .ok());
  }
  EXPECT_EQ(rx.rejected_total(), 0U);
}

TEST(LinkReceiver, CountsEveryReasonSeparately) {
  // One frame of each kind of fault lands in its own counter.
  LinkReceiver rx;
  EXPECT_TRUE(rx.accept(sync_frame(0)).ok());
  CanFrame bad_len = sync_frame(1);
  bad_len.len = 4;
  CanFrame bad_crc = sync_frame(1);
  bad_crc.data[0] ^= 0x01;
  CanFrame unknown = sync_frame(1);
  unknown.id = 0x7FF;
  CanFrame ext = sync_frame(1);
  ext.extended = true;
  rx.accept(bad_len);
  rx.accept(bad_crc);
  rx.accept(unknown);
  rx.accept(ext);
  rx.accept(sync_frame(0));  // repeated
  rx.accept(sync_frame(5));  // skipped
  EXPECT_EQ(rx.rejected(RejectReason::kWrongLength), 1U);
  EXPECT_EQ(rx.rejected(RejectReason::kBadCrc), 1U);
  EXPECT_EQ(rx.rejected(RejectReason::kUnknownId), 1U);
  EXPECT_EQ(rx.rejected(RejectReason::kUnsupportedFrame), 1U);
  EXPECT_EQ(rx.rejected(RejectReason::kRepeatedCounter), 1U);
  EXPECT_EQ(rx.rejected(RejectReason::kSkippedCounter), 1U);
  EXPECT_EQ(rx.rejected_total(), 6U);
  EXPECT_EQ(rx.accepted(), 1U);
}

TEST(LinkReceiver, OutOfRangeFrameLeavesTheSequence) {
  // An authentic frame with a bad value is refused and moves nothing (a random frame that passes
  // the CRC must not cost the genuine next one); within the window the next one is accepted.
  LinkReceiver rx(LinkReceiverConfig{8, true});
  EXPECT_TRUE(rx.accept(encode(ControllerStatus{}, 0).frame).ok());
  CanFrame f = encode(ControllerStatus{}, 1).frame;
  f.data[1] = static_cast<std::uint8_t>(f.data[1] | 0xF0U);  // mode 15
  const MessageSpec* spec = find_spec(f.id);
  ASSERT_NE(spec, nullptr);
  f.data[0] = compute_crc(*spec, f);
  EXPECT_EQ(rx.accept(f).reason, RejectReason::kOutOfRange);
  EXPECT_TRUE(rx.accept(encode(ControllerStatus{}, 2).frame).ok());
  EXPECT_EQ(rx.rejected(RejectReason::kOutOfRange), 1U);
  EXPECT_EQ(rx.lost_frames(), 1U);
}

// A stray that passes the CRC (here with the genuine next counter, or jumping ahead of it) costs
// the genuine stream nothing: the genuine next frame continues the one before the stray.
TEST(LinkReceiver, AStrayNeverCostsTheGenuineNextFrame) {
  LinkReceiver rx(LinkReceiverConfig{8, true});
  const auto depth = [](double d, std::uint8_t c) {
    return encode(PressureDepth{true, 0, d}, c).frame;
  };
  EXPECT_TRUE(rx.accept(depth(1.0, 3)).ok());
  EXPECT_TRUE(rx.accept(depth(9.0, 4)).ok());  // a stray with the genuine next counter
  EXPECT_TRUE(rx.accept(depth(1.0, 4)).ok());  // the genuine one
  EXPECT_TRUE(rx.accept(depth(9.0, 9)).ok());  // a stray jumping ahead (4 counted as lost)
  EXPECT_TRUE(rx.accept(depth(1.0, 5)).ok());  // the genuine one
  EXPECT_EQ(rx.accept(depth(1.0, 5)).reason, RejectReason::kRepeatedCounter);  // a true copy
  EXPECT_EQ(rx.accept(depth(9.0, 14)).reason, RejectReason::kSkippedCounter);  // a far jump
  EXPECT_TRUE(rx.accept(depth(1.0, 6)).ok());  // the jump did not move the sequence
  EXPECT_EQ(rx.strays_bypassed(), 2U);
  EXPECT_EQ(rx.lost_frames(), 4U);
}

// Two strays in a row that jump ahead (a slow sensor's ID flooded between two of its frames):
// the second jump does not replace the genuine frame as the one before the last, so the sender's
// next frame still continues it (before this rule it was refused: a genuine DVL or fix lost).
TEST(LinkReceiver, TwoStraysInARowNeverCostTheGenuineNextFrame) {
  LinkReceiver rx(LinkReceiverConfig{8, true});
  const auto depth = [](double d, std::uint8_t c) {
    return encode(PressureDepth{true, 0, d}, c).frame;
  };
  EXPECT_TRUE(rx.accept(depth(1.0, 3)).ok());
  EXPECT_TRUE(rx.accept(depth(1.0, 4)).ok());
  EXPECT_TRUE(rx.accept(depth(9.0, 9)).ok());   // a stray jumping ahead
  EXPECT_TRUE(rx.accept(depth(8.0, 12)).ok());  // another one, from the first
  EXPECT_TRUE(rx.accept(depth(1.0, 5)).ok());   // the genuine next frame
  EXPECT_TRUE(rx.accept(depth(1.0, 6)).ok());   // and the sequence goes on from it
  EXPECT_EQ(rx.strays_bypassed(), 1U);
  EXPECT_EQ(rx.jumps_bypassed(), 1U);  // the last one had jumped ahead: it was the stray
  EXPECT_EQ(rx.rejected_total(), 0U);
}

// Two frames with one counter, the second bypassing the first: either may be the sender's, so
// the bypass is not counted as one over a jump.
TEST(LinkReceiver, ABypassOverTheSameCounterIsNotABypassOverAJump) {
  LinkReceiver rx(LinkReceiverConfig{8, true});
  const auto depth = [](double d, std::uint8_t c) {
    return encode(PressureDepth{true, 0, d}, c).frame;
  };
  EXPECT_TRUE(rx.accept(depth(1.0, 3)).ok());
  EXPECT_TRUE(rx.accept(depth(1.0, 4)).ok());
  EXPECT_TRUE(rx.accept(depth(9.0, 4)).ok());  // the same counter, other bytes
  EXPECT_EQ(rx.strays_bypassed(), 1U);
  EXPECT_EQ(rx.jumps_bypassed(), 0U);
}

// The stray of the case above that the stray rules cannot cover: the first of two strays takes
// the sender's next counter exactly, the second jumps from it. Withdrawn by the application (its
// content refused), neither moves the sequence, and the sender's next frame is accepted.
TEST(LinkReceiver, RetractedStraysNeverCostTheGenuineNextFrame) {
  const auto depth = [](double d, std::uint8_t c) {
    return encode(PressureDepth{true, 0, d}, c).frame;
  };
  // Without retract: the genuine next frame is refused.
  LinkReceiver plain(LinkReceiverConfig{8, true});
  EXPECT_TRUE(plain.accept(depth(1.0, 11)).ok());
  EXPECT_TRUE(plain.accept(depth(9.0, 12)).ok());  // the stray takes the next counter
  EXPECT_TRUE(plain.accept(depth(8.0, 15)).ok());  // a second jumps from it
  EXPECT_FALSE(plain.accept(depth(1.0, 12)).ok());
  // With retract: both strays withdrawn, the genuine next frame continues the sequence.
  LinkReceiver rx(LinkReceiverConfig{8, true});
  EXPECT_TRUE(rx.accept(depth(1.0, 11)).ok());
  const CanFrame stray1 = depth(9.0, 12);
  EXPECT_TRUE(rx.accept(stray1).ok());
  EXPECT_TRUE(rx.retract(stray1));
  const CanFrame stray2 = depth(8.0, 15);
  EXPECT_TRUE(rx.accept(stray2).ok());
  EXPECT_EQ(rx.lost_frames(), 3U);  // 12..14 behind the jump, while it stands
  EXPECT_TRUE(rx.retract(stray2));
  EXPECT_EQ(rx.lost_frames(), 0U);  // withdrawn with it
  EXPECT_TRUE(rx.accept(depth(1.0, 12)).ok());
  EXPECT_EQ(rx.accept(depth(1.0, 12)).reason, RejectReason::kRepeatedCounter);  // a true copy
  EXPECT_TRUE(rx.accept(depth(1.0, 13)).ok());
  EXPECT_EQ(rx.retracted(), 2U);
  EXPECT_EQ(rx.accepted(), 5U);  // the strays passed the link; only their counters are withdrawn
  EXPECT_EQ(rx.lost_frames(), 0U);
}

// retract() withdraws only the last accept(), and only once: another frame since (on any ID), a
// refused frame, or a second call leave the sequence alone.
TEST(LinkReceiver, RetractWithdrawsOnlyTheLastAcceptedFrame) {
  const auto depth = [](double d, std::uint8_t c) {
    return encode(PressureDepth{true, 0, d}, c).frame;
  };
  LinkReceiver rx(LinkReceiverConfig{8, true});
  const CanFrame first = depth(1.0, 3);
  EXPECT_TRUE(rx.accept(first).ok());
  EXPECT_TRUE(rx.retract(first));  // the first frame on an ID: the ID has no sequence again
  EXPECT_FALSE(rx.retract(first));
  EXPECT_TRUE(rx.accept(depth(1.0, 9)).ok());  // any counter starts it
  const CanFrame next = depth(1.0, 10);
  EXPECT_TRUE(rx.accept(next).ok());
  EXPECT_TRUE(rx.accept(sync_frame(0)).ok());  // another ID in between
  EXPECT_FALSE(rx.retract(next));
  EXPECT_EQ(rx.accept(depth(1.0, 10)).reason, RejectReason::kRepeatedCounter);
  EXPECT_FALSE(rx.retract(depth(1.0, 10)));  // a refused frame has nothing to withdraw
  EXPECT_TRUE(rx.accept(depth(1.0, 11)).ok());
  rx.reset_sequences();
  EXPECT_FALSE(rx.retract(depth(1.0, 11)));
  EXPECT_EQ(rx.retracted(), 1U);
}

TEST(LinkReceiver, CorruptFramesDoNotDisturbTheSequence) {
  // A frame with a bad CRC carries no trustworthy counter, so the sequence is unchanged.
  LinkReceiver rx;
  EXPECT_TRUE(rx.accept(sync_frame(3)).ok());
  CanFrame bad = sync_frame(9);
  bad.data[0] ^= 0xFF;
  EXPECT_EQ(rx.accept(bad).reason, RejectReason::kBadCrc);
  EXPECT_TRUE(rx.accept(sync_frame(4)).ok());
}

TEST(LinkReceiver, ResetSequencesAcceptsAnyNextCounter) {
  // After a sender restart the application may forget the sequence.
  LinkReceiver rx;
  EXPECT_TRUE(rx.accept(sync_frame(3)).ok());
  rx.reset_sequences();
  EXPECT_TRUE(rx.accept(sync_frame(3)).ok());
}

TEST(LinkReceiver, CounterCheckCanBeDisabled) {
  // For tools reading concatenated logs: repeated counters pass when checking is off.
  LinkReceiver rx(LinkReceiverConfig{1, false});
  EXPECT_TRUE(rx.accept(sync_frame(3)).ok());
  EXPECT_TRUE(rx.accept(sync_frame(3)).ok());
}

}  // namespace
