// CommandQueue: the Commands one step takes, held between CanAdapter::poll() and step(), with
// a rule that keeps the safe commands first (docs/firmware.md, "Safe commands first").
//
// Commands queue in arrival order into kMaxQueuedCommands slots, except that:
//   1. the last kReservedSafeSlots slots take only a safe command (disarm or hold): any number of
//      other commands fills at most the slots before them, and the rest are dropped (counted);
//   2. a safe command equal in code to the newest queued command collapses into it (counted): a
//      burst of holds (or of disarms) takes one slot, and the mode change is the same;
//   3. a safe command that finds every slot taken replaces the newest queued command when it is
//      safer (rank disarm > hold > any other), else it collapses into it (counted). The newest
//      command is then safe (rule 1), and the step ends in the safer mode.
// So in every step in which a disarm arrived, a disarm is processed, after every command queued
// before it; a hold is processed unless a disarm after it supersedes it. A flood of any mix of
// Commands cannot starve either. (The link below the queue never drops a safe command for its
// rolling counter either: CanAdapter::poll().)
//
// Real-time safety: allocation-free, exception-free, O(1) per push.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "auv/firmware/core/vehicle_core.hpp"
#include "auv/protocol/messages.hpp"

namespace auv::firmware {

/// Commands held between poll() and step(), in slots of their own.
inline constexpr std::size_t kMaxQueuedCommands = kMaxCoreCommands;
/// Slots at the end of the queue that only a safe command may take.
inline constexpr std::size_t kReservedSafeSlots = 1;

/// 2 disarm, 1 hold, 0 every other command: which of two commands leaves the vehicle safer.
constexpr int safety_rank(proto::CommandCode c) {
  return c == proto::CommandCode::kDisarm ? 2 : (c == proto::CommandCode::kHold ? 1 : 0);
}

struct CommandQueueCounters {
  std::uint64_t queued = 0;      ///< commands given a slot
  std::uint64_t collapsed = 0;   ///< safe commands merged into an equal or safer newest command
  std::uint64_t superseded = 0;  ///< newest commands replaced by a safer one on a full queue
  std::uint64_t overflow = 0;    ///< other commands dropped: only the reserved slots were left
};

/// What push() did with one command.
enum class QueuePush : std::uint8_t { kQueued, kCollapsed, kSuperseded, kOverflow };

class CommandQueue {
 public:
  /// Rules 1-3 above for one arriving command.
  QueuePush push(const proto::Command& cmd);
  /// The commands of the step, in the order they are to be processed.
  std::size_t size() const { return size_; }
  const proto::Command& operator[](std::size_t i) const { return slots_[i]; }
  /// Empties the queue (the step took the commands); counters are kept.
  void clear() { size_ = 0; }
  const CommandQueueCounters& counters() const { return counters_; }

 private:
  /// Members' defaults (kHold); see CoreInputs::commands for why there is no `{}`.
  std::array<proto::Command, kMaxQueuedCommands> slots_;
  std::size_t size_ = 0;
  CommandQueueCounters counters_{};
};

}  // namespace auv::firmware
