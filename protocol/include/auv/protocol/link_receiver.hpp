// Per-link receiver: stateless decode plus the rolling-counter sequence check per CAN ID, with
// every rejection counted by reason. One LinkReceiver per bus the application listens on.
//
// Counter policy (AUTOSAR E2E profile 1 style, 4-bit counter, modulo 16), per CAN ID:
//   - the first valid frame on an ID is accepted and starts the sequence;
//   - delta = (counter - previous) mod 16; delta 0 -> kRepeatedCounter (frame refused);
//   - 1 <= delta <= max_counter_delta -> accepted; delta - 1 frames are counted as lost;
//   - delta > max_counter_delta -> kSkippedCounter (frame refused); the refused frame never moves
//     the sequence (a random frame that passes the CRC must not cost the genuine next one), it
//     only becomes the candidate: a frame with the candidate's next counter, before any frame is
//     accepted, restarts the sequence there, so a sender's jump (a restart) costs one frame;
//   - a frame with the next counter of the frame before the last one (and not a byte-identical
//     repeat of the last) is accepted too: the last accepted frame was a stray that took or
//     jumped over this frame's counter (strays_bypassed()). "The frame before the last" is the
//     last frame that continued its predecessor: a frame that jumped (delta > 1) after another
//     jump does not replace it, so two or more strays between two frames of a sender (a slow
//     sensor on a flooded ID) cost the sender's next frame nothing either (unless the first
//     stray took the sender's next counter: docs/protocol.md, "Counter");
//   - an out-of-range frame (authentic CRC, bad value) is refused and touches nothing: the next
//     frame of the sequence is judged against the last accepted one (its gap counted as lost);
//   - retract(): the application withdraws the counter verdict of the frame accept() just
//     accepted, because its content is certainly refused (a sample time the application's time
//     rules refuse whatever the step). The ID's sequence is put back as it was before that frame
//     (its lost-frame count too), so a stray that passed the CRC and the counter window costs the
//     sender's next frame nothing when the stray's content gives it away.
// The event-driven Command link (kDuplicateOnly, counter_rule()) differs: a repeat of the last
// counter is a duplicate (kRepeatedCounter, refused), any other value is accepted and nothing is
// counted as lost. A stray frame on 0x020 then never makes the legitimate topside's next command
// look like a jump, and a restarted topside's first command is accepted unless it repeats the last
// counter. Replay protection there comes from the arm nonce and the optional MAC, not the counter.
// Topside session start (accept(frame, rx_time_ns) with topside_session_gap): a frame of the
// topside (DBC sender "Topside": Command, HeartbeatTopside) that comes longer than
// topside_session_gap(spec) after the previous one on its ID starts a new sequence, as the first
// frame after start-up does: the topside is a console process that comes and goes, and a new one
// cannot know the previous one's counters. A console that listened that long before its first
// frame (auv-topside does) is never refused for its counter (docs/protocol.md, "Counter").
// Real-time safety: accept() is allocation-free, O(signals + messages); no I/O.
#pragma once

#include <array>
#include <cstdint>

#include "auv/protocol/can_frame.hpp"
#include "auv/protocol/codec.hpp"

namespace auv::proto {

/// How a link's rolling counter is judged.
enum class CounterRule : std::uint8_t {
  kWindow,         ///< 1..max_counter_delta accepted, repeat and larger jumps refused
  kDuplicateOnly,  ///< only a repeat of the last counter is refused (event-driven Command)
};
/// The rule of a message: kDuplicateOnly for Command, kWindow for every other message.
constexpr CounterRule counter_rule(const MessageSpec& spec) {
  return spec.kind == MessageKind::kCommand ? CounterRule::kDuplicateOnly : CounterRule::kWindow;
}

/// Silence after which a topside frame starts a new sequence on its ID: 1.2 cycle times for the
/// periodic heartbeat (a live sender's next frame always comes sooner), 250 ms for the event-driven
/// Command (a duplicate arrives within milliseconds of its original).
inline constexpr std::int64_t kTopsideCommandSessionGap_ns = 250'000'000;
constexpr std::int64_t topside_session_gap_ns(const MessageSpec& spec) {
  return spec.cycle_time_ms > 0 ? static_cast<std::int64_t>(spec.cycle_time_ms) * 1'200'000
                                : kTopsideCommandSessionGap_ns;
}
constexpr bool is_topside_message(const MessageSpec& spec) {
  return spec.sender == "Topside";
}

struct LinkReceiverConfig {
  /// Largest accepted counter step: 1 refuses a frame after any loss; up to 15.
  std::uint8_t max_counter_delta = 1;
  /// Check counters at all (off for tools reading logs that interleave several runs).
  bool check_counters = true;
  /// Apply the topside session start (needs accept(frame, rx_time_ns)); off keeps the plain rule.
  bool topside_session_start = false;
};

class LinkReceiver {
 public:
  explicit LinkReceiver(LinkReceiverConfig config = {});

  /// Decode one frame and account for it. The result's msg is set only when reason is kNone.
  AnyDecoded accept(const CanFrame& frame);
  /// The same with the frame's reception time (any monotonic clock, ns): with
  /// topside_session_start, a topside frame after topside_session_gap_ns() of silence on its ID
  /// starts a new sequence (accepted whatever its counter; counted in topside_sessions()).
  AnyDecoded accept(const CanFrame& frame, std::int64_t rx_time_ns);
  /// Decode and count one frame without its ID's rolling-counter rule, leaving that ID's
  /// sequence untouched: for a frame whose freshness a MAC proves once it verifies (a Sync and
  /// its SyncAuth in authenticated mode), so that a random frame passing only the CRC never takes
  /// the counter a genuine frame needs.
  AnyDecoded accept_unsequenced(const CanFrame& frame);
  /// Topside frames that started a new sequence after a silence (a new console session).
  std::uint64_t topside_sessions() const { return topside_sessions_; }

  std::uint64_t accepted() const { return accepted_; }
  std::uint64_t rejected(RejectReason reason) const {
    return rejected_[static_cast<std::size_t>(reason)];
  }
  std::uint64_t rejected_total() const;
  /// Frames missing inside tolerated counter gaps (1 < delta <= max_counter_delta).
  std::uint64_t lost_frames() const { return lost_frames_; }
  /// Frames accepted because they continued the frame before the last one (the last a stray).
  std::uint64_t strays_bypassed() const { return strays_bypassed_; }
  /// Of those, the frames whose last frame had jumped ahead of them (its counter not theirs):
  /// the last one then was the stray. (When the two share a counter the receiver cannot tell
  /// which of them is the sender's.)
  std::uint64_t jumps_bypassed() const { return jumps_bypassed_; }

  /// Withdraws the counter verdict of the last accept() (or accept(frame, rx_time_ns)), if that
  /// call was for `frame`'s ID and accepted it: the ID's sequence state (last, before, candidate,
  /// the last frame's bytes) and lost_frames() are restored as they were before it. The frame
  /// stays counted in accepted() (it passed the link) and in strays_bypassed() (what it showed of
  /// the sequence), and is counted in retracted(). Returns false (and changes nothing) when there
  /// is nothing to withdraw: another frame was accepted since, the frame was refused, or it came
  /// through accept_unsequenced().
  bool retract(const CanFrame& frame);
  /// Frames whose counter verdict was withdrawn by retract().
  std::uint64_t retracted() const { return retracted_; }

  /// Forget the sequence on every ID (e.g. after a sender restart); counters are kept.
  void reset_sequences();

 private:
  static constexpr std::uint8_t kNoCounter = 0xFF;
  LinkReceiverConfig config_;
  AnyDecoded accept_at(const CanFrame& frame, const std::int64_t* rx_time_ns);
  /// Topside session start: a topside message after more than the session gap on its link
  /// forgets the ID's sequence (counted in topside_sessions_); tracks up to four topside IDs.
  void follow_topside_session(const MessageSpec& spec, std::int64_t rx_time_ns);
  /// The counter rules of the header comment for an authentic frame (reason none or out of
  /// range): updates the ID's sequence state and returns the frame's reason (a refused counter
  /// turns kNone into kRepeatedCounter or kSkippedCounter; an out-of-range frame moves nothing).
  RejectReason judge_counter(const CanFrame& frame, const ValuesDecoded& d, RejectReason reason);
  /// The message of an accepted frame (`out.reason` none) and the accept/reject counters.
  AnyDecoded finish(AnyDecoded& out, const ValuesDecoded& d);
  std::array<std::uint8_t, kMaxStandardId + 1> last_counter_{};    ///< the sequence's last frame
  std::array<std::uint8_t, kMaxStandardId + 1> before_counter_{};  ///< the one before it
  /// The last frame continued its predecessor (delta 1, a bypass or a start): a jump after it
  /// makes it the frame before the last; a jump after a jump leaves that one.
  std::array<bool, kMaxStandardId + 1> last_chained_{};
  std::array<std::uint8_t, kMaxStandardId + 1> candidate_counter_{};         ///< last refused frame
  std::array<std::array<std::uint8_t, 8>, kMaxStandardId + 1> last_data_{};  ///< last's bytes
  /// Reception time of the last authentic frame on each topside ID (Command, HeartbeatTopside).
  struct TopsideLink {
    std::uint16_t id = 0;
    std::int64_t last_rx_ns = 0;
  };
  std::array<TopsideLink, 4> topside_{};
  std::uint64_t topside_sessions_ = 0;
  std::array<std::uint64_t, kRejectReasonCount> rejected_{};
  std::uint64_t accepted_ = 0;
  std::uint64_t lost_frames_ = 0;
  std::uint64_t strays_bypassed_ = 0;
  std::uint64_t jumps_bypassed_ = 0;
  std::uint64_t retracted_ = 0;
  /// The sequence state of one ID before the last accept() that accepted a frame (retract()).
  struct Undo {
    bool armed = false;
    std::uint16_t id = 0;
    std::uint8_t last = kNoCounter;
    std::uint8_t before = kNoCounter;
    std::uint8_t candidate = kNoCounter;
    bool chained = false;
    std::array<std::uint8_t, 8> last_data{};
    std::uint64_t lost_frames = 0;
  };
  Undo undo_{};
};

}  // namespace auv::proto
