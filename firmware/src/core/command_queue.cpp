#include "auv/firmware/core/command_queue.hpp"

namespace auv::firmware {

static_assert(kReservedSafeSlots >= 1 && kReservedSafeSlots < kMaxQueuedCommands);

QueuePush CommandQueue::push(const proto::Command& cmd) {
  const int rank = safety_rank(cmd.command);
  if (rank == 0) {
    if (size_ + kReservedSafeSlots >= slots_.size()) {
      ++counters_.overflow;
      return QueuePush::kOverflow;
    }
    slots_[size_++] = cmd;
    ++counters_.queued;
    return QueuePush::kQueued;
  }
  if (size_ > 0) {
    proto::Command& newest = slots_[size_ - 1];
    const int newest_rank = safety_rank(newest.command);
    if (newest.command == cmd.command) {
      ++counters_.collapsed;
      return QueuePush::kCollapsed;
    }
    if (size_ == slots_.size()) {
      if (rank > newest_rank) {
        newest = cmd;
        ++counters_.superseded;
        return QueuePush::kSuperseded;
      }
      ++counters_.collapsed;  // a hold after a queued disarm: the disarm already wins
      return QueuePush::kCollapsed;
    }
  }
  slots_[size_++] = cmd;
  ++counters_.queued;
  return QueuePush::kQueued;
}

}  // namespace auv::firmware
