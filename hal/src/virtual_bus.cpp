#include "auv/hal/virtual_bus.hpp"

#include <algorithm>

namespace auv::hal {

bool VirtualBusNode::Ring::push(const RxFrame& f) {
  if (size == slots.size()) {
    return false;
  }
  slots[(head + size) % slots.size()] = f;
  ++size;
  return true;
}

bool VirtualBusNode::Ring::pop(RxFrame& f) {
  if (size == 0) {
    return false;
  }
  f = slots[head];
  head = (head + 1) % slots.size();
  --size;
  return true;
}

VirtualBusNode::VirtualBusNode(VirtualBus& bus, std::size_t index, std::size_t tx_capacity,
                               std::size_t rx_capacity)
    : bus_(bus), index_(index) {
  tx_.slots.resize(std::max<std::size_t>(tx_capacity, 1));
  rx_.slots.resize(std::max<std::size_t>(rx_capacity, 1));
}

void VirtualBusNode::set_filter(std::span<const std::uint32_t> ids) {
  filter_.assign(ids.begin(), ids.end());
}

bool VirtualBusNode::accepts(const CanFrame& frame) const {
  if (filter_.empty()) {
    return true;
  }
  return !frame.extended && std::find(filter_.begin(), filter_.end(), frame.id) != filter_.end();
}

SendResult VirtualBusNode::send(const CanFrame& frame) {
  const bool malformed = frame.len > kMaxDataLength || frame.error ||
                         frame.id > (frame.extended ? kMaxExtendedId : kMaxStandardId);
  if (disconnected_ || malformed) {
    ++stats_.tx_errors;
    return SendResult::kError;
  }
  if (bus_.config_.auto_deliver) {
    ++stats_.tx_frames;
    bus_.deliver_one(*this, frame);
    return SendResult::kSent;
  }
  RxFrame queued{};
  queued.frame = frame;
  if (!tx_.push(queued)) {
    ++stats_.tx_no_space;
    return SendResult::kNoSpace;
  }
  ++stats_.tx_frames;
  return SendResult::kSent;
}

bool VirtualBusNode::receive(RxFrame& out) {
  if (disconnected_) {
    return false;
  }
  if (!rx_.pop(out)) {
    return false;
  }
  ++stats_.rx_frames;
  return true;
}

VirtualBus::VirtualBus(const VirtualBusConfig& config) : config_(config) {
  nodes_.reserve(config_.max_nodes);
}

VirtualBusNode* VirtualBus::attach() {
  if (nodes_.size() >= config_.max_nodes) {
    return nullptr;
  }
  nodes_.push_back(std::make_unique<VirtualBusNode>(*this, nodes_.size(), config_.tx_queue_capacity,
                                                    config_.rx_queue_capacity));
  return nodes_.back().get();
}

void VirtualBus::deliver_one(VirtualBusNode& sender, const CanFrame& frame) {
  RxFrame rx{};
  rx.frame = frame;
  rx.timestamp_ns = time_ns_;
  for (const auto& node : nodes_) {
    if (node.get() == &sender || node->disconnected_ || !node->accepts(frame)) {
      continue;
    }
    if (!node->rx_.push(rx)) {
      ++node->stats_.rx_drops;
    }
  }
  ++delivered_;
}

std::size_t VirtualBus::deliver() {
  std::size_t count = 0;
  for (;;) {
    VirtualBusNode* winner = nullptr;
    for (const auto& node : nodes_) {
      const RxFrame* head = node->tx_.front();
      if (head == nullptr) {
        continue;
      }
      // CAN arbitration: the lower identifier wins; a standard frame beats an extended one with
      // the same 11 base bits. Ties between nodes go to the lower node index.
      if (winner == nullptr) {
        winner = node.get();
        continue;
      }
      const CanFrame& a = head->frame;
      const CanFrame& b = winner->tx_.front()->frame;
      const std::uint32_t a_key = a.extended ? a.id : (a.id << 18U);
      const std::uint32_t b_key = b.extended ? b.id : (b.id << 18U);
      if (a_key < b_key || (a_key == b_key && !a.extended && b.extended)) {
        winner = node.get();
      }
    }
    if (winner == nullptr) {
      return count;
    }
    RxFrame f{};
    winner->tx_.pop(f);
    deliver_one(*winner, f.frame);
    ++count;
  }
}

}  // namespace auv::hal
