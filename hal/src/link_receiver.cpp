#include "auv/hal/link_receiver.hpp"

#include <numeric>

namespace auv::hal::proto {

LinkReceiver::LinkReceiver(LinkReceiverConfig config) : config_(config) {
  if (config_.max_counter_delta < 1) {
    config_.max_counter_delta = 1;
  }
  if (config_.max_counter_delta > kCounterModulo - 1) {
    config_.max_counter_delta = kCounterModulo - 1;
  }
  last_counter_.fill(kNoCounter);
}

void LinkReceiver::reset_sequences() {
  last_counter_.fill(kNoCounter);
}

std::uint64_t LinkReceiver::rejected_total() const {
  return std::accumulate(rejected_.begin() + 1, rejected_.end(), std::uint64_t{0});
}

AnyDecoded LinkReceiver::accept(const CanFrame& frame) {
  const ValuesDecoded d = decode_values(frame);
  AnyDecoded out{};
  out.spec = d.spec;
  out.counter = d.counter;
  out.reason = d.reason;
  const bool authentic = d.reason == RejectReason::kNone || d.reason == RejectReason::kOutOfRange;
  if (authentic && config_.check_counters) {
    std::uint8_t& last = last_counter_[d.spec->id];
    if (last != kNoCounter) {
      const auto delta =
          static_cast<std::uint8_t>((d.counter + kCounterModulo - last) % kCounterModulo);
      if (delta == 0) {
        out.reason = RejectReason::kRepeatedCounter;
      } else if (counter_rule(*d.spec) == CounterRule::kDuplicateOnly) {
        // any other counter is accepted; nothing is known about frames in between
      } else if (delta > config_.max_counter_delta) {
        out.reason = RejectReason::kSkippedCounter;
      } else if (out.reason == RejectReason::kNone) {
        lost_frames_ += static_cast<std::uint64_t>(delta - 1U);
      }
    }
    last = d.counter;
  }
  if (out.reason == RejectReason::kNone) {
    out.msg = make_message(*d.spec, d.values);
    ++accepted_;
  } else {
    ++rejected_[static_cast<std::size_t>(out.reason)];
  }
  return out;
}

}  // namespace auv::hal::proto
