// The in-process virtual bus: delivery, arbitration order, capacities, filters, determinism.
#include "auv/hal/virtual_bus.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace {
using namespace auv::hal;

CanFrame frame(std::uint32_t id, std::uint8_t first_byte = 0) {
  CanFrame f{};
  f.id = id;
  f.len = 1;
  f.data[0] = first_byte;
  return f;
}

TEST(VirtualBus, DeliversToEveryOtherNodeButNotTheSender) {
  // A frame sent by one node reaches all others exactly once.
  VirtualBus bus;
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  VirtualBusNode* c = bus.attach();
  ASSERT_EQ(a->send(frame(0x123, 7)), SendResult::kSent);
  RxFrame rx{};
  EXPECT_FALSE(a->receive(rx));
  ASSERT_TRUE(b->receive(rx));
  EXPECT_EQ(rx.frame, frame(0x123, 7));
  ASSERT_TRUE(c->receive(rx));
  EXPECT_FALSE(c->receive(rx));
  EXPECT_EQ(a->stats().tx_frames, 1U);
  EXPECT_EQ(b->stats().rx_frames, 1U);
}

TEST(VirtualBus, ArbitratesLowestIdFirst) {
  // With queued delivery, frames from several nodes come out in CAN priority order.
  VirtualBus bus(VirtualBusConfig{4, 8, 16, false});
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  VirtualBusNode* listener = bus.attach();
  a->send(frame(0x300));
  a->send(frame(0x010));  // behind 0x300 in a's own FIFO
  b->send(frame(0x200));
  b->send(frame(0x100));
  EXPECT_EQ(bus.deliver(), 4U);
  std::vector<std::uint32_t> order;
  RxFrame rx{};
  while (listener->receive(rx)) {
    order.push_back(rx.frame.id);
  }
  // Heads compete: 0x200 beats 0x300; then 0x100 beats 0x300; then 0x300, then 0x010.
  EXPECT_EQ(order, (std::vector<std::uint32_t>{0x200, 0x100, 0x300, 0x010}));
}

TEST(VirtualBus, FullTransmitQueueAnswersNoSpace) {
  // The third frame into a two-frame queue is refused and counted, not lost silently.
  VirtualBus bus(VirtualBusConfig{2, 2, 16, false});
  VirtualBusNode* a = bus.attach();
  bus.attach();
  EXPECT_EQ(a->send(frame(1)), SendResult::kSent);
  EXPECT_EQ(a->send(frame(2)), SendResult::kSent);
  EXPECT_EQ(a->send(frame(3)), SendResult::kNoSpace);
  EXPECT_EQ(a->stats().tx_no_space, 1U);
  bus.deliver();
  EXPECT_EQ(a->send(frame(3)), SendResult::kSent);
}

TEST(VirtualBus, FullReceiveQueueDropsAndCounts) {
  // A receiver that does not read loses frames beyond its capacity, and knows how many.
  VirtualBus bus(VirtualBusConfig{2, 4, 3, true});
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  for (std::uint8_t i = 0; i < 5; ++i) {
    EXPECT_EQ(a->send(frame(0x10, i)), SendResult::kSent);
  }
  EXPECT_EQ(b->stats().rx_drops, 2U);
  RxFrame rx{};
  ASSERT_TRUE(b->receive(rx));
  EXPECT_EQ(rx.frame.data[0], 0);  // the oldest frames are kept
}

TEST(VirtualBus, FilterPassesOnlyListedIds) {
  // An exact-ID filter hides every other ID.
  VirtualBus bus;
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  const std::array<std::uint32_t, 2> ids{0x100, 0x101};
  b->set_filter(ids);
  a->send(frame(0x100));
  a->send(frame(0x102));
  a->send(frame(0x101));
  RxFrame rx{};
  ASSERT_TRUE(b->receive(rx));
  EXPECT_EQ(rx.frame.id, 0x100U);
  ASSERT_TRUE(b->receive(rx));
  EXPECT_EQ(rx.frame.id, 0x101U);
  EXPECT_FALSE(b->receive(rx));
}

TEST(VirtualBus, StampsFramesWithBusTime) {
  // The timestamp is the simulated time at delivery, so lock-step runs are reproducible.
  VirtualBus bus;
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  bus.set_time_ns(50'000'000);
  a->send(frame(1));
  bus.set_time_ns(100'000'000);
  a->send(frame(2));
  RxFrame rx{};
  ASSERT_TRUE(b->receive(rx));
  EXPECT_EQ(rx.timestamp_ns, 50'000'000);
  ASSERT_TRUE(b->receive(rx));
  EXPECT_EQ(rx.timestamp_ns, 100'000'000);
}

TEST(VirtualBus, DisconnectedNodeCannotSendOrReceive) {
  // A dead transceiver: sends fail with kError, nothing arrives, others are unaffected.
  VirtualBus bus;
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  a->set_disconnected(true);
  EXPECT_EQ(a->send(frame(1)), SendResult::kError);
  EXPECT_EQ(a->stats().tx_errors, 1U);
  b->send(frame(2));
  RxFrame rx{};
  EXPECT_FALSE(a->receive(rx));
  a->set_disconnected(false);
  b->send(frame(3));
  ASSERT_TRUE(a->receive(rx));
  EXPECT_EQ(rx.frame.id, 3U);
}

TEST(VirtualBus, RefusesMalformedFrames) {
  // A 9-byte or 12-bit-ID "standard" frame cannot exist on a CAN bus.
  VirtualBus bus;
  VirtualBusNode* a = bus.attach();
  CanFrame f = frame(0x800);
  EXPECT_EQ(a->send(f), SendResult::kError);
  f = frame(0x10);
  f.len = 9;
  EXPECT_EQ(a->send(f), SendResult::kError);
}

TEST(VirtualBus, AttachStopsAtMaxNodes) {
  // Capacity is fixed at construction.
  VirtualBus bus(VirtualBusConfig{2, 1, 1, true});
  EXPECT_NE(bus.attach(), nullptr);
  EXPECT_NE(bus.attach(), nullptr);
  EXPECT_EQ(bus.attach(), nullptr);
}

std::vector<RxFrame> scripted_run() {
  VirtualBus bus(VirtualBusConfig{3, 8, 64, false});
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  VirtualBusNode* c = bus.attach();
  std::vector<RxFrame> seen;
  for (std::uint32_t step = 0; step < 20; ++step) {
    bus.set_time_ns(static_cast<std::int64_t>(step) * 1000);
    a->send(frame(0x200 + step % 3, static_cast<std::uint8_t>(step)));
    b->send(frame(0x100 + step % 5, static_cast<std::uint8_t>(step)));
    bus.deliver();
    RxFrame rx{};
    while (c->receive(rx)) {
      seen.push_back(rx);
    }
  }
  return seen;
}

TEST(VirtualBus, IdenticalScriptsGiveIdenticalTraffic) {
  // Determinism: two runs of the same script see the same frames, order and timestamps.
  const auto first = scripted_run();
  const auto second = scripted_run();
  ASSERT_EQ(first.size(), 40U);
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].frame, second[i].frame);
    EXPECT_EQ(first[i].timestamp_ns, second[i].timestamp_ns);
  }
}

}  // namespace
