#include "auv/protocol/link_receiver.hpp"

#include <algorithm>
#include <numeric>

namespace auv::proto {

LinkReceiver::LinkReceiver(LinkReceiverConfig config) : config_(config) {
  if (config_.max_counter_delta < 1) {
    config_.max_counter_delta = 1;
  }
  if (config_.max_counter_delta > kCounterModulo - 1) {
    config_.max_counter_delta = kCounterModulo - 1;
  }
  last_counter_.fill(kNoCounter);
  before_counter_.fill(kNoCounter);
  candidate_counter_.fill(kNoCounter);
}

void LinkReceiver::reset_sequences() {
  undo_.armed = false;
  last_counter_.fill(kNoCounter);
  before_counter_.fill(kNoCounter);
  candidate_counter_.fill(kNoCounter);
}

std::uint64_t LinkReceiver::rejected_total() const {
  return std::accumulate(rejected_.begin() + 1, rejected_.end(), std::uint64_t{0});
}

AnyDecoded LinkReceiver::accept(const CanFrame& frame) {
  return accept_at(frame, nullptr);
}

AnyDecoded LinkReceiver::finish(AnyDecoded& out, const ValuesDecoded& d) {
  if (out.reason == RejectReason::kNone) {
    out.msg = make_message(*d.spec, d.values);
    ++accepted_;
  } else {
    ++rejected_[static_cast<std::size_t>(out.reason)];
  }
  return out;
}

AnyDecoded LinkReceiver::accept_unsequenced(const CanFrame& frame) {
  const ValuesDecoded d = decode_values(frame);
  AnyDecoded out{};
  out.spec = d.spec;
  out.counter = d.counter;
  out.reason = d.reason;
  return finish(out, d);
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
  undo_.armed = false;
  if (authentic && config_.check_counters) {
    const std::uint16_t id = d.spec->id;
    const Undo before{true,
                      id,
                      last_counter_[id],
                      before_counter_[id],
                      candidate_counter_[id],
                      last_chained_[id],
                      last_data_[id],
                      lost_frames_};
    if (config_.topside_session_start && rx_time_ns != nullptr && is_topside_message(*d.spec)) {
      follow_topside_session(*d.spec, *rx_time_ns);
    }
    out.reason = judge_counter(frame, d, out.reason);
    if (out.reason == RejectReason::kNone) {
      undo_ = before;
    }
  }
  return finish(out, d);
}

bool LinkReceiver::retract(const CanFrame& frame) {
  if (!undo_.armed || undo_.id != frame.id) {
    return false;
  }
  const std::uint16_t id = undo_.id;
  last_counter_[id] = undo_.last;
  before_counter_[id] = undo_.before;
  candidate_counter_[id] = undo_.candidate;
  last_chained_[id] = undo_.chained;
  last_data_[id] = undo_.last_data;
  lost_frames_ = undo_.lost_frames;
  undo_.armed = false;
  ++retracted_;
  return true;
}

void LinkReceiver::follow_topside_session(const MessageSpec& spec, std::int64_t rx_time_ns) {
  TopsideLink* link = nullptr;
  for (TopsideLink& l : topside_) {
    if (l.id == spec.id || l.id == 0) {
      link = &l;
      break;
    }
  }
  if (link == nullptr) {
    return;
  }
  std::uint8_t& last = last_counter_[spec.id];
  const bool seen = link->id != 0;
  if (seen && last != kNoCounter && rx_time_ns - link->last_rx_ns > topside_session_gap_ns(spec)) {
    last = kNoCounter;
    ++topside_sessions_;
  }
  link->id = spec.id;
  link->last_rx_ns = rx_time_ns;
}

RejectReason LinkReceiver::judge_counter(const CanFrame& frame, const ValuesDecoded& d,
                                         RejectReason reason) {
  std::uint8_t& last = last_counter_[d.spec->id];
  std::uint8_t& before = before_counter_[d.spec->id];
  std::uint8_t& candidate = candidate_counter_[d.spec->id];
  std::array<std::uint8_t, 8>& last_data = last_data_[d.spec->id];
  const auto delta_from = [&](std::uint8_t from) {
    return static_cast<std::uint8_t>((d.counter + kCounterModulo - from) % kCounterModulo);
  };
  const auto in_window = [&](std::uint8_t from) {
    const std::uint8_t delta = delta_from(from);
    return from != kNoCounter && delta >= 1 && delta <= config_.max_counter_delta;
  };
  std::array<std::uint8_t, 8> data{};
  std::copy_n(frame.data.begin(), std::min<std::size_t>(frame.len, data.size()), data.begin());
  const bool in_range = reason == RejectReason::kNone;
  bool& chained = last_chained_[d.spec->id];
  if (last == kNoCounter) {
    if (in_range) {  // the first frame on the ID starts the sequence
      last = d.counter;
      before = kNoCounter;
      last_data = data;
      chained = true;
    }
  } else if (counter_rule(*d.spec) == CounterRule::kDuplicateOnly) {
    // any other counter than the last is accepted; nothing is known about frames in between
    if (delta_from(last) == 0) {
      reason = RejectReason::kRepeatedCounter;
    }
    last = d.counter;
  } else if (in_range && in_window(last)) {
    lost_frames_ += static_cast<std::uint64_t>(delta_from(last) - 1U);
    const bool continues = delta_from(last) == 1;
    if (continues || chained || before == kNoCounter) {
      before = last;
    }
    chained = continues;
    last = d.counter;
    last_data = data;
    candidate = kNoCounter;
  } else if (in_range && before != kNoCounter && delta_from(before) == 1 &&
             !(delta_from(last) == 0 && data == last_data)) {
    // The frame continues the one before the last: the last was a stray that only passed the
    // CRC (it took this frame's counter or jumped ahead of it); the sequence goes on from here.
    ++strays_bypassed_;
    jumps_bypassed_ += delta_from(last) != 0 ? 1U : 0U;
    last = d.counter;
    chained = true;
    last_data = data;
    candidate = kNoCounter;
  } else if (in_range && candidate != kNoCounter && delta_from(candidate) == 1) {
    // Two frames in a row agree on a new sequence (a restarted sender): it restarts here. The
    // old sequence's last frame stays the one before, so should the two have been strays, the
    // genuine next frame still continues it.
    before = last;
    last = d.counter;
    last_data = data;
    candidate = kNoCounter;
    chained = true;
  } else if (in_range) {  // an out-of-range frame touches nothing
    reason = delta_from(last) == 0 ? RejectReason::kRepeatedCounter : RejectReason::kSkippedCounter;
    candidate = d.counter;  // never the sequence itself: a stray must not move it
  }
  return reason;
}

}  // namespace auv::proto
