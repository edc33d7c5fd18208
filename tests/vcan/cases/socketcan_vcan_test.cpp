// SocketCanBus and the candump log format against the Linux kernel's real vcan driver and
// can-utils (cansend, candump, canplayer). Run as root with vcan0 up (see tests/vcan/): inside
// the QEMU guest on hosts without CAN. Without vcan0 every test FAILS; none is skipped.
#include <gtest/gtest.h>
#include <net/if.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "auv/hal/candump_log.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/socketcan_bus.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"
#include "vcan_support.hpp"

namespace {
using namespace auv::hal;
using namespace auv::proto;
using namespace auv::vcan_test;

constexpr std::int64_t kMs = 1'000'000;

CanFrame make(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f{};
  f.id = id;
  for (const std::uint8_t b : bytes) {
    f.data[f.len++] = b;
  }
  return f;
}

class Vcan : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_NE(if_nametoindex("vcan0"), 0U)
        << "vcan0 does not exist: run through tests/vcan/run-vcan-tests.sh";
    ASSERT_EQ(sh("ip link set dev vcan0 up"), 0);
  }
  void TearDown() override {
    // Whatever a test did to vcan0, the next one starts with it up.
    sh("ip link set dev vcan0 up");
  }
  static SocketCanBus* open_or_fail(SocketCanBus& bus, const SocketCanConfig& cfg) {
    std::string error;
    EXPECT_TRUE(bus.open(cfg, error)) << error;
    return bus.is_open() ? &bus : nullptr;
  }
  static SocketCanConfig config(const std::string& interface) {
    SocketCanConfig cfg;
    cfg.interface = interface;
    return cfg;
  }
};

TEST_F(Vcan, CansendFrameReachesOurReceive) {
  // A frame written by can-utils' cansend is read back, identifier and bytes intact.
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  ASSERT_EQ(sh("cansend vcan0 123#DEADBEEF"), 0);
  RxFrame rx;
  ASSERT_TRUE(receive_within(bus, rx, 3000));
  EXPECT_EQ(rx.frame, make(0x123, {0xDE, 0xAD, 0xBE, 0xEF}));
  EXPECT_EQ(bus.stats().rx_frames, 1U);
}

TEST_F(Vcan, ExtendedAndRemoteFramesAreReportedAsSuch) {
  // The frame type survives the mapping from struct can_frame.
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  ASSERT_EQ(sh("cansend vcan0 1ABCDEF0#0102 && cansend vcan0 321#R"), 0);
  RxFrame rx;
  ASSERT_TRUE(receive_within(bus, rx, 3000));
  EXPECT_TRUE(rx.frame.extended);
  EXPECT_EQ(rx.frame.id, 0x1ABCDEF0U);
  ASSERT_TRUE(receive_within(bus, rx, 3000));
  EXPECT_TRUE(rx.frame.rtr);
  EXPECT_EQ(rx.frame.id, 0x321U);
}

TEST_F(Vcan, KernelTimestampsMarkArrivalNotRead) {
  // SO_TIMESTAMPNS: a frame read 500 ms after it arrived carries its arrival time, on both clocks.
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  ASSERT_EQ(sh("cansend vcan0 124#01"), 0);
  const std::int64_t after_send_mono = monotonic_ns();
  sleep_ms(500);
  RxFrame rx;
  ASSERT_TRUE(receive_within(bus, rx, 3000));
  const std::int64_t read_mono = monotonic_ns();
  const std::int64_t read_wall = realtime_ns();
  EXPECT_LE(rx.timestamp_ns, after_send_mono);
  EXPECT_GE(read_mono - rx.timestamp_ns, 400 * kMs);
  EXPECT_LT(read_mono - rx.timestamp_ns, 30'000 * kMs);
  EXPECT_GE(read_wall - rx.wall_time_ns, 400 * kMs);
  EXPECT_LT(read_wall - rx.wall_time_ns, 30'000 * kMs);
}

TEST_F(Vcan, ReceiveBufferIsEnlarged) {
  // The socket asks for 1 MiB (SO_RCVBUFFORCE as root); the kernel reports double what it grants.
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  int size = 0;
  socklen_t len = sizeof(size);
  ASSERT_EQ(getsockopt(bus.fd(), SOL_SOCKET, SO_RCVBUF, &size, &len), 0);
  EXPECT_GE(size, 1 << 20);
}

TEST_F(Vcan, SentFramesAppearInCandumpExactly) {
  // What we send is what candump -L logs, line for line and in order.
  Candump dump("vcan0", "/tmp/sent.log");
  ASSERT_TRUE(dump.wait_ready());
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  std::vector<CanFrame> sent;
  for (std::uint8_t i = 0; i < 10; ++i) {
    sent.push_back(encode(Sync{i, 50U * i}, i).frame);
    sent.push_back(encode(DvlVelocity{true, 7, 0.1 * i, -0.2, 0.05}, i).frame);
  }
  CanFrame ext = make(0x1234567, {9});
  ext.extended = true;
  sent.push_back(ext);
  for (const CanFrame& f : sent) {
    ASSERT_EQ(bus.send(f), SendResult::kSent);
  }
  sleep_ms(500);
  dump.stop();
  std::vector<CanFrame> logged;
  for (const CandumpRecord& r : read_log("/tmp/sent.log")) {
    EXPECT_EQ(r.interface, "vcan0");
    if (r.frame.id != Candump::kProbeId) {
      logged.push_back(r.frame);
    }
  }
  EXPECT_EQ(logged, sent);
  EXPECT_EQ(bus.stats().tx_frames, sent.size());
}

TEST_F(Vcan, ExactIdFiltersPassOnlyListedStandardDataFrames) {
  // Filters on 0x100 and 0x200 let through exactly those; not 0x101, not extended 0x100, not RTR.
  SocketCanBus bus;
  SocketCanConfig cfg = config("vcan0");
  cfg.accept_ids = {0x100, 0x200};
  ASSERT_NE(open_or_fail(bus, cfg), nullptr);
  ASSERT_EQ(sh("cansend vcan0 100#01 && cansend vcan0 101#02 && cansend vcan0 00000100#03 && "
               "cansend vcan0 100#R && cansend vcan0 7FF#04 && cansend vcan0 200#05"),
            0);
  const std::vector<RxFrame> got = drain(bus, 700);
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(got[0].frame, make(0x100, {0x01}));
  EXPECT_EQ(got[1].frame, make(0x200, {0x05}));
}

TEST_F(Vcan, ErrorFramesAreCountedAndBusOffDetected) {
  // A CAN_ERR_BUSOFF error frame sets bus_off (never returned as data); CAN_ERR_RESTARTED clears
  // it.
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  ASSERT_EQ(sh("cansend vcan0 20000040#0000000000000000"), 0);  // CAN_ERR_FLAG | CAN_ERR_BUSOFF
  RxFrame rx;
  EXPECT_FALSE(receive_within(bus, rx, 700));
  EXPECT_EQ(bus.stats().error_frames, 1U);
  EXPECT_TRUE(bus.stats().bus_off);
  EXPECT_EQ(bus.stats().bus_off_events, 1U);
  ASSERT_EQ(sh("cansend vcan0 20000100#0000000000000000"), 0);  // CAN_ERR_RESTARTED
  EXPECT_FALSE(receive_within(bus, rx, 700));
  EXPECT_FALSE(bus.stats().bus_off);
  EXPECT_EQ(bus.stats().error_frames, 2U);
  ASSERT_EQ(sh("cansend vcan0 125#AA"), 0);
  ASSERT_TRUE(receive_within(bus, rx, 3000));
  EXPECT_EQ(rx.frame, make(0x125, {0xAA}));
  EXPECT_EQ(bus.stats().bus_off_events, 1U);
}

TEST_F(Vcan, EnobufsIsCountedAndTheSenderGoesOn) {
  // A transmit queue with no room (txqueuelen 1, pfifo limit 0) answers ENOBUFS at once: every
  // send is kNoSpace and counted, nothing leaks to listeners; once the queue has room again the
  // same bus sends normally.
  sh("ip link del dev vcan1 2>/dev/null");
  ASSERT_EQ(sh("ip link add dev vcan1 type vcan && ip link set dev vcan1 txqueuelen 1 && "
               "ip link set dev vcan1 up && tc qdisc replace dev vcan1 root pfifo limit 0"),
            0);
  SocketCanBus sender;
  SocketCanBus listener;
  ASSERT_NE(open_or_fail(sender, config("vcan1")), nullptr);
  ASSERT_NE(open_or_fail(listener, config("vcan1")), nullptr);
  const CanFrame f = encode(Heartbeat{0, NodeState::kOperational, 1, Health::kOk, 0, 0}, 0).frame;
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(sender.send(f), SendResult::kNoSpace) << i;
  }
  EXPECT_EQ(sender.stats().tx_no_space, 50U);
  EXPECT_EQ(sender.stats().tx_frames, 0U);
  EXPECT_EQ(sender.stats().last_errno, ENOBUFS);
  EXPECT_TRUE(drain(listener, 300).empty());
  ASSERT_EQ(sh("tc qdisc del dev vcan1 root"), 0);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(sender.send(f), SendResult::kSent) << i;
  }
  EXPECT_EQ(drain(listener, 500).size(), 5U);
  EXPECT_EQ(sender.stats().tx_frames, 5U);
  sh("ip link del dev vcan1");
}

TEST_F(Vcan, InterfaceDownAndUpIsSurvived) {
  // While vcan0 is down sends fail and are counted (ENETDOWN); after it comes back up the same
  // bus object sends and receives again, without being reopened.
  SocketCanBus bus;
  SocketCanBus peer;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  ASSERT_NE(open_or_fail(peer, config("vcan0")), nullptr);
  ASSERT_EQ(sh("ip link set dev vcan0 down"), 0);
  // The kernel reports ENETDOWN once on each bound socket; it is counted, the socket is kept.
  RxFrame rx;
  EXPECT_FALSE(bus.receive(rx));
  EXPECT_EQ(bus.stats().rx_errors, 1U);
  EXPECT_EQ(bus.stats().last_errno, ENETDOWN);
  const CanFrame f = make(0x130, {1, 2, 3});
  EXPECT_EQ(bus.send(f), SendResult::kError);
  EXPECT_EQ(bus.stats().tx_errors, 1U);
  EXPECT_EQ(bus.stats().last_errno, ENETDOWN);
  ASSERT_EQ(sh("ip link set dev vcan0 up"), 0);
  EXPECT_EQ(bus.send(f), SendResult::kSent);
  ASSERT_TRUE(receive_within(peer, rx, 3000));
  EXPECT_EQ(rx.frame, f);
  ASSERT_EQ(sh("cansend vcan0 131#04"), 0);
  ASSERT_TRUE(receive_within(bus, rx, 3000));
  EXPECT_EQ(rx.frame, make(0x131, {4}));
  EXPECT_EQ(bus.stats().reopens, 0U);
}

TEST_F(Vcan, InterfaceDeletedAndRecreatedIsReopened) {
  // If the interface disappears (ENXIO/ENODEV) the bus re-opens it by name once it exists again.
  sh("ip link del dev vcan2 2>/dev/null");
  ASSERT_EQ(sh("ip link add dev vcan2 type vcan && ip link set dev vcan2 up"), 0);
  SocketCanBus bus;
  SocketCanConfig cfg = config("vcan2");
  cfg.reopen_interval_ms = 0;
  ASSERT_NE(open_or_fail(bus, cfg), nullptr);
  ASSERT_EQ(sh("ip link del dev vcan2"), 0);
  const CanFrame f = make(0x140, {7});
  EXPECT_EQ(bus.send(f), SendResult::kError);
  ASSERT_EQ(sh("ip link add dev vcan2 type vcan && ip link set dev vcan2 up"), 0);
  SocketCanBus peer;
  ASSERT_NE(open_or_fail(peer, config("vcan2")), nullptr);
  SendResult r = SendResult::kError;
  for (int i = 0; i < 20 && r != SendResult::kSent; ++i) {
    r = bus.send(f);
    sleep_ms(50);
  }
  EXPECT_EQ(r, SendResult::kSent);
  EXPECT_EQ(bus.stats().reopens, 1U);
  RxFrame rx;
  ASSERT_TRUE(receive_within(peer, rx, 3000));
  EXPECT_EQ(rx.frame, f);
  sh("ip link del dev vcan2");
}

TEST_F(Vcan, ReceiveQueueOverflowIsCountedAsDrops) {
  // SO_RXQ_OVFL: with a tiny receive buffer and nobody reading, lost frames are counted, and
  // received + dropped equals sent.
  SocketCanBus slow;
  SocketCanConfig cfg = config("vcan0");
  cfg.rcvbuf_bytes = 1;  // the kernel rounds up to its minimum
  cfg.accept_ids = {0x150};
  ASSERT_NE(open_or_fail(slow, cfg), nullptr);
  SocketCanBus sender;
  ASSERT_NE(open_or_fail(sender, config("vcan0")), nullptr);
  constexpr int kSent = 2000;
  for (int i = 0; i < kSent; ++i) {
    ASSERT_EQ(sender.send(make(0x150, {static_cast<std::uint8_t>(i)})), SendResult::kSent);
  }
  const std::size_t first = drain(slow, 300).size();
  // The drop count rides on the next frame queued, so send one more after draining.
  ASSERT_EQ(sender.send(make(0x150, {0xFF})), SendResult::kSent);
  const std::size_t last = drain(slow, 500).size();
  EXPECT_EQ(last, 1U);
  EXPECT_GT(slow.stats().rx_drops, 0U);
  EXPECT_EQ(first + last + slow.stats().rx_drops, static_cast<std::size_t>(kSent) + 1);
}

TEST_F(Vcan, CorruptProtocolFramesFromCansendAreRejectedByReason) {
  // End to end: a protocol ID with a wrong CRC and one with 3 bytes, written by cansend, are
  // refused by the LinkReceiver and counted under their reasons.
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  CanFrame good = encode(PressureDepth{true, 5, 12.5}, 0).frame;
  const std::string good_text = format_candump_frame(good);
  CanFrame bad = good;
  bad.data[3] ^= 0x01;
  ASSERT_EQ(sh("cansend vcan0 " + good_text + " && cansend vcan0 " + format_candump_frame(bad) +
               " && cansend vcan0 210#010203"),
            0);
  LinkReceiver link;
  std::vector<RejectReason> reasons;
  for (const RxFrame& rx : drain(bus, 700)) {
    reasons.push_back(link.accept(rx.frame).reason);
  }
  EXPECT_EQ(reasons, (std::vector<RejectReason>{RejectReason::kNone, RejectReason::kBadCrc,
                                                RejectReason::kWrongLength}));
}

TEST_F(Vcan, RecordedCandumpLogReplayedWithCanplayerDecodesToTheSameMessages) {
  // Record protocol traffic with candump -L, replay the log with canplayer, and decode the replay:
  // the same messages, in the same order, with no rejection.
  Candump dump("vcan0", "/tmp/record.log");
  ASSERT_TRUE(dump.wait_ready());
  SocketCanBus bus;
  ASSERT_NE(open_or_fail(bus, config("vcan0")), nullptr);
  std::vector<CanFrame> sent;
  for (std::uint8_t k = 0; k < 40; ++k) {
    sent.push_back(encode(Sync{k, 50U * k}, k).frame);
    sent.push_back(encode(ThrusterSetpoints{0, true, {1.0 * k, -2.0, 3.5}}, k).frame);
    sent.push_back(encode(Ahrs{true, static_cast<std::uint16_t>(50 * k), 0.01 * k, 0.5}, k).frame);
    sent.push_back(encode(ControllerStatus{VehicleMode::kTracking, 2, 1, k,
                                           static_cast<std::uint16_t>(200 + k)},
                          k)
                       .frame);
  }
  for (const CanFrame& f : sent) {
    ASSERT_EQ(bus.send(f), SendResult::kSent);
  }
  sleep_ms(500);
  dump.stop();

  // The recording decodes to the sent messages.
  LinkReceiver recorded_link;
  std::vector<CanFrame> recorded;
  for (const CandumpRecord& r : read_log("/tmp/record.log")) {
    if (r.frame.id != Candump::kProbeId) {
      recorded.push_back(r.frame);
      EXPECT_TRUE(recorded_link.accept(r.frame).ok());
    }
  }
  ASSERT_EQ(recorded, sent);

  // Replay: only protocol IDs, so stray probes cannot interfere.
  SocketCanBus listener;
  SocketCanConfig cfg = config("vcan0");
  for (const MessageSpec& m : kMessages) {
    cfg.accept_ids.push_back(m.id);
  }
  ASSERT_NE(open_or_fail(listener, cfg), nullptr);
  ASSERT_EQ(sh("canplayer -I /tmp/record.log"), 0);
  LinkReceiver replay_link;
  std::vector<AnyMessage> replayed;
  for (const RxFrame& rx : drain(listener, 1000)) {
    const AnyDecoded d = replay_link.accept(rx.frame);
    EXPECT_TRUE(d.ok()) << to_string(d.reason);
    replayed.push_back(d.msg);
  }
  std::vector<AnyMessage> expected;
  expected.reserve(sent.size());
  for (const CanFrame& f : sent) {
    expected.push_back(decode_any(f).msg);
  }
  EXPECT_EQ(replayed.size(), expected.size());
  EXPECT_TRUE(replayed == expected);
  EXPECT_EQ(replay_link.rejected_total(), 0U);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST_F(Vcan, LiveDecodeToolSeesEveryFrameOfTheLiveTrafficTool) {
  // auv-can-decode --interface decodes everything auv-can-traffic --live sends, rejecting none.
  const std::string cmd = std::string("sh -c '") + AUV_CAN_DECODE_EXE +
                          " --interface vcan0 --duration-s 6 --summary-only > /tmp/live.txt & "
                          "sleep 1; " +
                          AUV_CAN_TRAFFIC_EXE +
                          " --live vcan0 --duration-s 1 > /tmp/traffic.txt; wait'";
  ASSERT_EQ(sh(cmd), 0);
  const std::string traffic = slurp("/tmp/traffic.txt");
  const std::string live = slurp("/tmp/live.txt");
  // "sent <n> frames ...": the count parses whole (strtoul reports what it consumed).
  const std::string prefix = "sent ";
  ASSERT_EQ(traffic.compare(0, prefix.size(), prefix), 0) << traffic;
  char* end = nullptr;
  const unsigned long sent = std::strtoul(traffic.c_str() + prefix.size(), &end, 10);
  ASSERT_EQ(std::string(end).compare(0, 7, " frames"), 0) << traffic;
  EXPECT_GT(sent, 300UL);
  const std::string expected =
      "frames: " + std::to_string(sent) + "  accepted: " + std::to_string(sent) + "  rejected: 0";
  EXPECT_NE(live.find(expected), std::string::npos) << live << "\nexpected: " << expected;
  EXPECT_NE(live.find("rx_drops=0"), std::string::npos) << live;
}

}  // namespace
