// The tests' one sender of protocol frames: every test that plays another node (LoopBench's
// vehicle, the real-time SensorFeeder) encodes through proto::TxCounters, the codec's
// rolling counters (one per CAN ID, advanced only for a frame that came out), as the simulator
// and auv-topside do. A message the codec refuses (non-finite, bad instance) is not sent.
#pragma once

#include "auv/hal/can_bus.hpp"
#include "auv/protocol/codec.hpp"

namespace auv::firmware::test {

class FrameEncoder {
 public:
  /// Encodes `msg` with its ID's next counter and sends it on `bus`; kError when the codec
  /// refused the message (nothing sent), else the bus's answer.
  template <typename M>
  hal::SendResult send(hal::CanBus& bus, const M& msg) {
    const proto::Encoded e = tx_.encode(msg);
    if (e.status == proto::EncodeStatus::kNotFinite ||
        e.status == proto::EncodeStatus::kBadInstance) {
      return hal::SendResult::kError;
    }
    return bus.send(e.frame);
  }
  const proto::TxCounters& counters() const { return tx_; }

 private:
  proto::TxCounters tx_;
};

}  // namespace auv::firmware::test
