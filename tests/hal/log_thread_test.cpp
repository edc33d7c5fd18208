// The real-time frame log: LoggingCanBus over a FrameLog ring (each frame its own time, nothing
// written until the consumer drains, a full ring counted and never blocking), the allocation-free
// line formatter, and LogThread (periodic drains, a final pass at stop, SCHED_OTHER).
#include "auv/hal/log_thread.hpp"

#include <gtest/gtest.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "auv/hal/candump_log.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/virtual_bus.hpp"

namespace {
using namespace auv::hal;

CanFrame make(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f{};
  f.id = id;
  for (const std::uint8_t b : bytes) {
    f.data[f.len++] = b;
  }
  return f;
}

std::vector<std::string> read_lines(const std::string& path) {
  std::vector<std::string> out;
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) {
    return out;
  }
  char buf[256];
  while (std::fgets(buf, sizeof(buf), f) != nullptr) {
    std::string s(buf);
    if (!s.empty() && s.back() == '\n') {
      s.pop_back();
    }
    out.push_back(s);
  }
  std::fclose(f);
  return out;
}

TEST(CandumpFormat, BufferFormatterGivesTheSameBytes) {
  // The allocation-free formatter the logger uses writes exactly format_candump_line's bytes.
  CanFrame ext = make(0x1ABCDEF, {0x00, 0x11});
  ext.extended = true;
  CanFrame rtr = make(0x123, {});
  rtr.rtr = true;
  rtr.len = 3;
  CanFrame err = make(0x004, {0, 4, 0, 0, 0, 0, 0, 0});
  err.error = true;
  const CanFrame full = make(0x7FF, {1, 2, 3, 4, 5, 6, 7, 0xFF});
  for (const CanFrame& f : {ext, rtr, err, full, make(0x7, {})}) {
    char buf[candump_line_capacity(5)];
    const std::size_t n = format_candump_line_to(buf, sizeof(buf), 1436509052249713000, "vcan0", f);
    ASSERT_GT(n, 0U);
    EXPECT_EQ(std::string(buf, n), format_candump_line(1436509052249713000, "vcan0", f));
    EXPECT_EQ(buf[n], '\0');
  }
  EXPECT_EQ(format_candump_line(1436509052249713000, "vcan0", full),
            "(1436509052.249713) vcan0 7FF#01020304050607FF");
  char small[20];
  EXPECT_EQ(format_candump_line_to(small, sizeof(small), 0, "vcan0", full), 0U);
}

TEST(FrameLog, LoggingBusStampsEachFrameWithItsOwnTime) {
  // Received frames carry their bus time; sent frames the clock read at the send, not one time
  // per step. Nothing reaches the file before the consumer drains.
  const std::string path = ::testing::TempDir() + "frame_log_stamps.log";
  VirtualBus bus;
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  CandumpWriter w;
  std::string error;
  ASSERT_TRUE(w.open(path, error)) << error;
  FrameLog log(w, "can0");
  constexpr std::int64_t kEpoch = 1'000'000'000'000'000'000LL;
  LoggingCanBus logged(*a, log, kEpoch, TxStamp::kClock);

  const std::int64_t before = monotonic_ns();
  ASSERT_EQ(logged.send(make(0x10, {1})), SendResult::kSent);
  std::this_thread::sleep_for(std::chrono::milliseconds(3));
  ASSERT_EQ(logged.send(make(0x11, {2})), SendResult::kSent);
  const std::int64_t after = monotonic_ns();
  bus.set_time_ns(2'000'000);
  b->send(make(0x20, {3}));
  bus.set_time_ns(7'000'000);
  b->send(make(0x21, {4}));
  RxFrame rx{};
  ASSERT_TRUE(logged.receive(rx));
  ASSERT_TRUE(logged.receive(rx));
  EXPECT_EQ(log.pending(), 4U);
  EXPECT_TRUE(read_lines(path).empty());

  EXPECT_EQ(log.drain(), 4U);
  EXPECT_EQ(log.drained(), 4U);
  const std::vector<std::string> lines = read_lines(path);
  ASSERT_EQ(lines.size(), 4U);
  CandumpRecord r0, r1, r2, r3;
  ASSERT_TRUE(parse_candump_line(lines[0], r0, error)) << error;
  ASSERT_TRUE(parse_candump_line(lines[1], r1, error)) << error;
  ASSERT_TRUE(parse_candump_line(lines[2], r2, error)) << error;
  ASSERT_TRUE(parse_candump_line(lines[3], r3, error)) << error;
  EXPECT_EQ(r0.frame, make(0x10, {1}));
  EXPECT_EQ(r1.frame, make(0x11, {2}));
  // Sent: the clock at each send (us resolution in the file), >= 3 ms apart.
  EXPECT_GE(r0.wall_time_ns, kEpoch + before / 1000 * 1000);
  EXPECT_LE(r1.wall_time_ns, kEpoch + after);
  EXPECT_GE(r1.wall_time_ns - r0.wall_time_ns, 2'999'000);
  // Received: epoch + each frame's own bus time.
  EXPECT_EQ(lines[2], "(1000000000.002000) can0 020#03");
  EXPECT_EQ(lines[3], "(1000000000.007000) can0 021#04");
  std::remove(path.c_str());
}

TEST(FrameLog, ReorderWindowWritesTheLogInTimeOrder) {
  // auv-fw's case: a frame received during the step (kernel time t) is handed over after the
  // frames the step then sent (t + 1 ms). With a window the file is in time order; a record later
  // than the window is still written, and counted out of order.
  const std::string path = ::testing::TempDir() + "frame_log_reorder.log";
  CandumpWriter w;
  std::string error;
  ASSERT_TRUE(w.open(path, error)) << error;
  FrameLog log(w, "can0");
  log.set_reorder_window_ns(100'000'000);
  constexpr std::int64_t kMs = 1'000'000;
  constexpr std::int64_t kT0 = 1'000'000'000'000'000'000LL;
  const auto push = [&](std::int64_t t_ms, std::uint32_t id) {
    ASSERT_TRUE(log.push(FrameLogRecord{kT0 + t_ms * kMs, make(id, {}), FrameDirection::kSent}));
  };
  for (int step = 0; step < 10; ++step) {
    push(50 * static_cast<std::int64_t>(step) + 1, 0x100);  // sent by step k
    push(50 * static_cast<std::int64_t>(step),
         0x200);  // received at step k's start, handed over after
    (void)log.drain();
  }
  EXPECT_LT(read_lines(path).size(), 20U);  // the newest 100 ms are still held
  push(0, 0x300);                           // far too late: written out of order
  log.finish();
  const std::vector<std::string> lines = read_lines(path);
  ASSERT_EQ(lines.size(), 21U);
  std::int64_t previous = 0;
  int backwards = 0;
  for (const std::string& line : lines) {
    CandumpRecord r;
    ASSERT_TRUE(parse_candump_line(line, r, error)) << error;
    backwards += r.wall_time_ns < previous ? 1 : 0;
    previous = r.wall_time_ns;
  }
  EXPECT_EQ(backwards, 1);  // only the late record
  EXPECT_EQ(log.late_records(), 1U);
  EXPECT_EQ(lines[0], "(1000000000.000000) can0 200#");
  EXPECT_EQ(lines[1], "(1000000000.001000) can0 100#");
  std::remove(path.c_str());
}

TEST(FrameLog, FullRingDropsAndCountsWithoutHoldingFramesBack) {
  // The loop never waits for the logger: past the ring's capacity records are dropped and
  // counted, the frames themselves still cross the bus, and the ones kept are written in order.
  const std::string path = ::testing::TempDir() + "frame_log_full.log";
  VirtualBusConfig cfg;
  cfg.tx_queue_capacity = 8;
  cfg.rx_queue_capacity = 2 * kFrameLogCapacity;
  VirtualBus bus(cfg);
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  CandumpWriter w;
  std::string error;
  ASSERT_TRUE(w.open(path, error)) << error;
  FrameLog log(w, "vcan0");
  LoggingCanBus logged(*a, log, 0, TxStamp::kBusTime);
  const std::size_t n = kFrameLogCapacity + 100;
  for (std::size_t i = 0; i < n; ++i) {
    logged.set_time_ns(static_cast<std::int64_t>(i) * 1000);
    ASSERT_EQ(logged.send(make(static_cast<std::uint32_t>(i & 0x7FF), {})), SendResult::kSent);
  }
  std::size_t received = 0;
  RxFrame rx{};
  while (b->receive(rx)) {
    ++received;
  }
  EXPECT_EQ(received, n);
  EXPECT_EQ(log.dropped(), 100U);
  EXPECT_EQ(logged.dropped(), 100U);
  EXPECT_EQ(log.drain(), kFrameLogCapacity);
  const std::vector<std::string> lines = read_lines(path);
  ASSERT_EQ(lines.size(), kFrameLogCapacity);
  EXPECT_EQ(lines.front(), "(0000000000.000000) vcan0 000#");
  EXPECT_EQ(
      lines.back(),
      format_candump_line(static_cast<std::int64_t>(kFrameLogCapacity - 1) * 1000, "vcan0",
                          make(static_cast<std::uint32_t>((kFrameLogCapacity - 1) & 0x7FF), {})));
  std::remove(path.c_str());
}

TEST(LogThread, DrainsPeriodicallyAndCompletelyAtStop) {
  // Every drain is called each period on the log thread; stop() makes a final pass so everything
  // pushed before it is in the file; no drain can be added while it runs.
  const std::string path = ::testing::TempDir() + "log_thread.log";
  CandumpWriter w;
  std::string error;
  ASSERT_TRUE(w.open(path, error)) << error;
  FrameLog log(w, "vcan0");
  std::atomic<int> second_calls{0};
  std::atomic<bool> on_other_thread{true};
  const std::thread::id main_id = std::this_thread::get_id();
  LogThread t(5'000'000);
  ASSERT_TRUE(t.add_drain([&] {
    on_other_thread = on_other_thread && std::this_thread::get_id() != main_id;
    log.drain();
  }));
  ASSERT_TRUE(t.add_drain([&] { ++second_calls; }));
  ASSERT_TRUE(t.start(error)) << error;
  EXPECT_FALSE(t.add_drain([] {}));
  EXPECT_FALSE(t.start(error));

  FrameLogRecord r;
  r.frame = make(0x100, {0xAA});
  ASSERT_TRUE(log.push(r));
  // The periodic pass writes it without any stop.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (log.drained() < 1U && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(log.drained(), 1U);
  EXPECT_EQ(read_lines(path).size(), 1U);  // flushed by the pass

  // A burst pushed just before stop() is complete afterwards.
  for (int i = 0; i < 1000; ++i) {
    r.wall_time_ns = i;
    ASSERT_TRUE(log.push(r));
  }
  t.stop();
  EXPECT_FALSE(t.running());
  EXPECT_EQ(log.pending(), 0U);
  EXPECT_EQ(log.drained(), 1001U);
  EXPECT_EQ(read_lines(path).size(), 1001U);
  EXPECT_GE(t.passes(), 2U);
  EXPECT_EQ(second_calls.load(), static_cast<int>(t.passes()));
  EXPECT_TRUE(on_other_thread.load());
  t.stop();  // idempotent
  std::remove(path.c_str());
}

TEST(LogThread, RunsSchedOtherEvenWhenStartedFromAFifoThread) {
  // The logger never inherits the loop's SCHED_FIFO (where the test may raise itself to it).
  sched_param fifo{};
  fifo.sched_priority = 10;
  const int old_policy = sched_getscheduler(0);
  sched_param old_param{};
  sched_getparam(0, &old_param);
  const bool raised = sched_setscheduler(0, SCHED_FIFO, &fifo) == 0;
  std::atomic<int> policy{-1};
  {
    LogThread t;
    ASSERT_TRUE(t.add_drain([&] { policy = sched_getscheduler(0); }));
    std::string error;
    ASSERT_TRUE(t.start(error)) << error;
    t.stop();
  }
  if (raised) {
    sched_setscheduler(0, old_policy, &old_param);
  }
  EXPECT_EQ(policy.load(), SCHED_OTHER) << "creator raised to SCHED_FIFO: " << raised;
}

}  // namespace
