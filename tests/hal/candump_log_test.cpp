// candump log format: byte-exact output as Debian 12 can-utils writes it, strict parsing.
#include "auv/hal/candump_log.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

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

TEST(CandumpFormat, MatchesCanUtilsLogLines) {
  // The example line of the can-utils documentation, byte for byte.
  EXPECT_EQ(
      format_candump_line(1436509052249713000, "vcan0", make(0x123, {0xDE, 0xAD, 0xBE, 0xEF})),
      "(1436509052.249713) vcan0 123#DEADBEEF");
  EXPECT_EQ(format_candump_line(5'000'001'000, "can0", make(0x7, {})),
            "(0000000005.000001) can0 007#");
}

TEST(CandumpFormat, WritesExtendedRemoteAndErrorFrames) {
  // Extended IDs use 8 digits, RTR frames 'R' (with DLC if non-zero), error frames CAN_ERR_FLAG.
  CanFrame ext = make(0x1ABCDEF, {0x00, 0x11});
  ext.extended = true;
  EXPECT_EQ(format_candump_frame(ext), "01ABCDEF#0011");
  CanFrame rtr = make(0x123, {});
  rtr.rtr = true;
  EXPECT_EQ(format_candump_frame(rtr), "123#R");
  rtr.len = 3;
  EXPECT_EQ(format_candump_frame(rtr), "123#R3");
  CanFrame err = make(0x40, {0, 0, 0, 0, 0, 0, 0, 0});
  err.error = true;
  EXPECT_EQ(format_candump_frame(err), "20000040#0000000000000000");
}

TEST(CandumpParse, ReadsWhatCandumpWrites) {
  // Each frame type parses back to the same frame and timestamp.
  CanFrame ext = make(0x1ABCDEF, {0x00, 0x11});
  ext.extended = true;
  CanFrame rtr = make(0x123, {});
  rtr.rtr = true;
  rtr.len = 2;
  CanFrame err = make(0x4, {0, 4, 0, 0, 0, 0, 0, 0});
  err.error = true;
  for (const CanFrame& f : {make(0x123, {0xDE, 0xAD}), make(0x7FF, {}), ext, rtr, err}) {
    CandumpRecord r{};
    std::string error;
    const std::string line = format_candump_line(1436509052249713000, "vcan0", f);
    ASSERT_TRUE(parse_candump_line(line, r, error)) << line << ": " << error;
    EXPECT_EQ(r.frame, f) << line;
    EXPECT_EQ(r.interface, "vcan0");
    EXPECT_EQ(r.wall_time_ns, 1436509052249713000);
  }
}

TEST(CandumpParse, AcceptsLowerCaseHexAndTrailingNewline) {
  // Hand-written logs and cansend-style input are accepted.
  CandumpRecord r{};
  std::string error;
  ASSERT_TRUE(parse_candump_line("(1.5) vcan1 1a2#deadbeef\n", r, error)) << error;
  EXPECT_EQ(r.frame, make(0x1A2, {0xDE, 0xAD, 0xBE, 0xEF}));
  EXPECT_EQ(r.wall_time_ns, 1'500'000'000);
}

TEST(CandumpParse, RejectsMalformedLinesWithAReason) {
  // Every malformed line is refused and says why.
  const char* bad[] = {
      "",
      "1436509052.249713 vcan0 123#00",      // no parentheses
      "(1436509052.249713 vcan0 123#00",     // unterminated
      "(abc.def) vcan0 123#00",              // not a number
      "(1.0) vcan0",                         // no frame
      "(1.0) vcan0 123",                     // no '#'
      "(1.0) vcan0 800#00",                  // 11-bit id above 0x7FF
      "(1.0) vcan0 12#00",                   // 2-digit id
      "(1.0) vcan0 123#0",                   // odd digits
      "(1.0) vcan0 123#000102030405060708",  // 9 bytes
      "(1.0) vcan0 123#zz",                  // not hex
      "(1.0) vcan0 123##100",                // CAN FD
      "(171797062914.434710) vcan0 010#00",  // ns overflow int64 (fuzz finding: signed overflow)
      "(0.-250100) vcan0 010#00",            // negative fraction (fuzz finding: time < 0)
      "(-0.250100) vcan0 010#00",            // "-0" seconds
      "(1.0) vcan0 20000004#R",              // error frame marked remote (fuzz: no round trip)
  };
  for (const char* line : bad) {
    CandumpRecord r{};
    std::string error;
    EXPECT_FALSE(parse_candump_line(line, r, error)) << line;
    EXPECT_FALSE(error.empty()) << line;
  }
}

TEST(CandumpFile, WriterAndReaderRoundTripAndCountBadLines) {
  // A written log reads back frame for frame; a corrupt line in the middle is skipped and counted.
  const std::string path = ::testing::TempDir() + "candump_roundtrip.log";
  CandumpWriter w;
  std::string error;
  ASSERT_TRUE(w.open(path, error)) << error;
  for (std::uint8_t i = 0; i < 10; ++i) {
    ASSERT_TRUE(w.write(1'000'000'000LL + i * 1000LL, "vcan0", make(0x100U + i, {i, 0xAA})));
  }
  w.close();
  EXPECT_EQ(w.written(), 10U);
  {
    std::FILE* f = std::fopen(path.c_str(), "a");
    ASSERT_NE(f, nullptr);
    std::fputs("garbage\n\n(2.000000) vcan0 7FF#01\n", f);
    std::fclose(f);
  }
  CandumpReader r;
  ASSERT_TRUE(r.open(path, error)) << error;
  CandumpRecord rec{};
  for (std::uint8_t i = 0; i < 10; ++i) {
    ASSERT_TRUE(r.next(rec));
    EXPECT_EQ(rec.frame, make(0x100U + i, {i, 0xAA}));
    EXPECT_EQ(rec.wall_time_ns, 1'000'000'000LL + i * 1000LL);
  }
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.frame, make(0x7FF, {0x01}));
  EXPECT_FALSE(r.next(rec));
  EXPECT_EQ(r.bad_lines(), 1U);
  EXPECT_NE(r.last_error().find("line 11"), std::string::npos) << r.last_error();
  std::remove(path.c_str());
}

TEST(CandumpFile, OpenReportsMissingFile) {
  // A missing log is an error with the path and reason, not an empty run.
  CandumpReader r;
  std::string error;
  EXPECT_FALSE(r.open("/nonexistent/dir/x.log", error));
  EXPECT_NE(error.find("/nonexistent/dir/x.log"), std::string::npos);
}

TEST(LoggingCanBus, RecordsSentAndReceivedFrames) {
  // The decorator logs what crosses it in both directions, stamped epoch + bus time.
  const std::string path = ::testing::TempDir() + "logging_bus.log";
  VirtualBus bus;
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  CandumpWriter w;
  std::string error;
  ASSERT_TRUE(w.open(path, error));
  LoggingCanBus logged(*a, w, "vcan0", 1'000'000'000'000'000'000LL);
  logged.set_time_ns(1000);
  bus.set_time_ns(1000);
  ASSERT_EQ(logged.send(make(0x10, {1})), SendResult::kSent);
  bus.set_time_ns(2000);
  b->send(make(0x20, {2}));
  RxFrame rx{};
  ASSERT_TRUE(logged.receive(rx));
  w.close();
  CandumpReader r;
  ASSERT_TRUE(r.open(path, error));
  CandumpRecord rec{};
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(format_candump_line(rec.wall_time_ns, rec.interface, rec.frame),
            "(1000000000.000001) vcan0 010#01");
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(format_candump_line(rec.wall_time_ns, rec.interface, rec.frame),
            "(1000000000.000002) vcan0 020#02");
  std::remove(path.c_str());
}

TEST(CandumpReplayBus, PlaysALogBackInOrderWithRelativeTimes) {
  // Frames come back as logged, timed from the first frame; error frames only reach the stats.
  const std::string path = ::testing::TempDir() + "replay.log";
  {
    std::ofstream f(path);  // closed at the end of the block, also on a failing ASSERT
    ASSERT_TRUE(f) << path;
    f << "(100.000000) vcan0 010#01\n(100.050000) vcan1 011#02\n"
         "(100.100000) vcan0 20000040#0000000000000000\n(100.150000) vcan0 012#03\n";
  }
  CandumpReplayBus bus;
  std::string error;
  ASSERT_TRUE(bus.open(path, error)) << error;
  EXPECT_EQ(bus.size(), 4U);
  RxFrame rx{};
  ASSERT_TRUE(bus.receive(rx));
  EXPECT_EQ(rx.frame, make(0x010, {1}));
  EXPECT_EQ(rx.timestamp_ns, 0);
  EXPECT_EQ(rx.wall_time_ns, 100'000'000'000);
  ASSERT_TRUE(bus.receive(rx));
  EXPECT_EQ(rx.timestamp_ns, 50'000'000);
  ASSERT_TRUE(bus.receive(rx));
  EXPECT_EQ(rx.frame, make(0x012, {3}));
  EXPECT_FALSE(bus.receive(rx));
  EXPECT_EQ(bus.stats().rx_frames, 3U);
  EXPECT_EQ(bus.stats().error_frames, 1U);
  EXPECT_EQ(bus.send(make(0x100, {})), SendResult::kSent);
  EXPECT_EQ(bus.stats().tx_frames, 1U);

  // Only one interface, paced by replay time.
  ASSERT_TRUE(bus.open(path, error, "vcan0"));
  bus.set_pacing(true);
  bus.set_time_ns(0);
  ASSERT_TRUE(bus.receive(rx));
  EXPECT_EQ(rx.frame.id, 0x010U);
  EXPECT_FALSE(bus.receive(rx));  // the error frame is logged at 100 ms
  bus.set_time_ns(200'000'000);
  ASSERT_TRUE(bus.receive(rx));
  EXPECT_EQ(rx.frame.id, 0x012U);
  std::remove(path.c_str());
}

TEST(CandumpReplayBus, RefusesLogsWithMalformedLines) {
  // A damaged log is an error with the line, not a silently shorter replay.
  const std::string path = ::testing::TempDir() + "replay_bad.log";
  {
    std::ofstream f(path);
    ASSERT_TRUE(f) << path;
    f << "(1.0) vcan0 010#01\n(1.1) vcan0 010#0\n";
  }
  CandumpReplayBus bus;
  std::string error;
  EXPECT_FALSE(bus.open(path, error));
  EXPECT_NE(error.find("line 2"), std::string::npos) << error;
  std::remove(path.c_str());
}

}  // namespace
