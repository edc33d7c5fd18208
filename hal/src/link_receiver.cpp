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
  return accept_at(frame, nullptr);
}

AnyDecoded LinkReceiver::accept_unsequenced(const CanFrame& frame) {
  const ValuesDecoded d = decode_values(frame);
  AnyDecoded out{};
  out.spec = d.spec;
  out.counter = d.counter;
  out.reason = d.reason;
  if (out.reason == RejectReason::kNone) {
    out.msg = make_message(*d.spec, d.values);
    ++accepted_;
  } else {
    ++rejected_[static_cast<std::size_t>(out.reason)];
  }
  return out;
}

AnyDecoded LinkReceiver::accept(const CanFrame& frame, std::int64_t rx_time_ns) {
  return accept_at(frame, &rx_time_ns);
}

AnyDecoded LinkReceiver::accept_at(const CanFrame& frame, const std::int64_t* rx_time_ns) {
  const ValuesDecoded d = decode_values(frame);
  AnyDecoded out{};
  out.spec = d.spec;
  out.counter = d.counter;
  out.reason = d.reason;
  const bool authentic = d.reason == RejectReason::kNone || d.reason == RejectReason::kOutOfRange;
  if (authentic && config_.check_counters) {
    std::uint8_t& last = last_counter_[d.spec->id];
    if (config_.topside_session_start && rx_time_ns != nullptr && is_topside_message(*d.spec)) {
      TopsideLink* link = nullptr;
      for (TopsideLink& l : topside_) {
        if (l.id == d.spec->id || l.id == 0) {
          link = &l;
          break;
        }
      }
      if (link != nullptr) {
        const bool seen = link->id != 0;
        if (seen && last != kNoCounter &&
            *rx_time_ns - link->last_rx_ns > topside_session_gap_ns(*d.spec)) {
          last = kNoCounter;
          ++topside_sessions_;
        }
        link->id = d.spec->id;
        link->last_rx_ns = *rx_time_ns;
      }
    }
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
