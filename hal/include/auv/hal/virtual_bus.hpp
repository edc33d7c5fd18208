// An in-process CAN bus with several nodes, deterministic: for tests, lock-step simulation and
// benchmarks. Single-threaded: all nodes and the bus are used from one thread.
//
// Model: each node has a fixed-capacity transmit queue and receive queue (allocated when the
// node is attached, never afterwards). send() queues the frame (kNoSpace when the queue is full);
// deliver() then arbitrates like CAN: repeatedly the lowest ID among the heads of all transmit
// queues wins (ties: lower node index), and the frame is copied to every other node's receive
// queue whose filter accepts it, stamped with the bus time (set_time_ns). A full receive queue
// drops the frame for that node and counts it in that node's rx_drops. With auto_deliver the
// bus delivers inside every send(), which keeps strict send order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "auv/hal/can_bus.hpp"

namespace auv::hal {

struct VirtualBusConfig {
  std::size_t max_nodes = 8;
  std::size_t tx_queue_capacity = 64;   ///< frames per node
  std::size_t rx_queue_capacity = 256;  ///< frames per node
  bool auto_deliver = true;
};

class VirtualBus;

/// One node's view of the bus; implements CanBus. Owned by its VirtualBus.
class VirtualBusNode final : public CanBus {
 public:
  SendResult send(const CanFrame& frame) override;
  bool receive(RxFrame& out) override;
  BusStats stats() const override { return stats_; }

  /// Accept only these standard IDs (exact match); empty = accept everything. Start-up only.
  void set_filter(std::span<const std::uint32_t> ids);
  /// Simulate a dead transceiver: sends fail with kError and nothing is received while set.
  void set_disconnected(bool disconnected) { disconnected_ = disconnected; }
  std::size_t index() const { return index_; }

  VirtualBusNode(VirtualBus& bus, std::size_t index, std::size_t tx_capacity,
                 std::size_t rx_capacity);

 private:
  friend class VirtualBus;
  struct Ring {
    std::vector<RxFrame> slots;
    std::size_t head = 0;
    std::size_t size = 0;
    bool push(const RxFrame& f);
    bool pop(RxFrame& f);
    const RxFrame* front() const { return size == 0 ? nullptr : &slots[head]; }
  };
  bool accepts(const CanFrame& frame) const;

  VirtualBus& bus_;
  std::size_t index_;
  Ring tx_;
  Ring rx_;
  std::vector<std::uint32_t> filter_;
  bool disconnected_ = false;
  BusStats stats_{};
};

class VirtualBus {
 public:
  explicit VirtualBus(const VirtualBusConfig& config = {});
  VirtualBus(const VirtualBus&) = delete;
  VirtualBus& operator=(const VirtualBus&) = delete;

  /// Add a node (start-up only: allocates its queues). nullptr when max_nodes is reached.
  /// The node lives as long as the bus.
  VirtualBusNode* attach();

  /// Deliver every queued frame in arbitration order. Returns the number of frames delivered.
  std::size_t deliver();

  /// Bus time stamped on delivered frames (RxFrame::timestamp_ns), ns. Simulated, monotonic by
  /// the caller's contract.
  void set_time_ns(std::int64_t t_ns) { time_ns_ = t_ns; }
  std::int64_t time_ns() const { return time_ns_; }
  /// Frames delivered since construction.
  std::uint64_t delivered() const { return delivered_; }

 private:
  friend class VirtualBusNode;
  void deliver_one(VirtualBusNode& sender, const CanFrame& frame);

  VirtualBusConfig config_;
  std::vector<std::unique_ptr<VirtualBusNode>> nodes_;
  std::int64_t time_ns_ = 0;
  std::uint64_t delivered_ = 0;
};

}  // namespace auv::hal
