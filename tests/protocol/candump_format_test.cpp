// The candump parser on hostile input (docs/testing.md, "Fuzzing"): no integer overflow on a large
// timestamp, no negative time, and every accepted line re-formats to a line that parses to the same
// record (round trip over the sample logs in docs/logs and over edge cases); the reader on
// directories, read errors and endless lines.
#include "auv/protocol/candump_format.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "auv/hal/candump_log.hpp"

namespace {
using namespace auv::proto;
using namespace auv::hal;

bool parse(const std::string& line, CandumpRecord& r, std::string& error) {
  return parse_candump_line(line, r, error);
}

/// The property: an accepted line re-formats to a line the parser accepts, which gives the same
/// record (the time truncated to the microseconds candump writes).
void expect_round_trip(const std::string& line) {
  CandumpRecord a{};
  std::string error;
  ASSERT_TRUE(parse(line, a, error)) << line << ": " << error;
  const std::string again = format_candump_line(a.wall_time_ns, a.interface, a.frame);
  CandumpRecord b{};
  ASSERT_TRUE(parse(again, b, error)) << line << " -> " << again << ": " << error;
  EXPECT_EQ(b.wall_time_ns, a.wall_time_ns / 1000 * 1000) << line << " -> " << again;
  EXPECT_EQ(b.interface, a.interface) << line;
  EXPECT_EQ(b.frame, a.frame) << line << " -> " << again;
  // And the re-formatted line is a fixed point.
  EXPECT_EQ(format_candump_line(b.wall_time_ns, b.interface, b.frame), again);
}

// 9'999'999'999 s (10 digits, as candump pads) times 1e9 overflowed int64: undefined behaviour,
// then a negative time whose re-formatted line the parser refused. Above kMaxCandumpSeconds is
// refused; kMaxCandumpSeconds itself with 9 fraction digits fits and round-trips.
TEST(CandumpParseHostile, LargeTimestampsAreRefusedNotOverflowed) {
  CandumpRecord r{};
  std::string error;
  for (const char* line : {"(9999999999.000000) vcan0 123#00", "(9223372036.000000) vcan0 123#00",
                           "(99999999999999999999999.5) vcan0 123#00"}) {
    EXPECT_FALSE(parse(line, r, error)) << line;
    EXPECT_NE(error.find("timestamp above 9223372035 s"), std::string::npos) << line << error;
  }
  ASSERT_TRUE(parse("(9223372035.999999999) vcan0 123#00", r, error)) << error;
  EXPECT_EQ(r.wall_time_ns, 9'223'372'035'999'999'999LL);
  expect_round_trip("(9223372035.999999999) vcan0 123#00");
  // Leading zeros are padding, not a larger number.
  ASSERT_TRUE(parse("(000000000000000000001.5) vcan0 123#00", r, error)) << error;
  EXPECT_EQ(r.wall_time_ns, 1'500'000'000LL);
}

// A wall time is never negative and the timestamp is digits only: "-0.5" (from_chars read -0)
// and "1.-5" (a negative fraction) used to be accepted.
TEST(CandumpParseHostile, NegativeAndSignedTimestampsAreRefused) {
  for (const char* line :
       {"(-1.000000) vcan0 123#00", "(-0.500000) vcan0 123#00", "(1.-5) vcan0 123#00",
        "(+1.000000) vcan0 123#00", "(1.+5) vcan0 123#00", "( 1.000000) vcan0 123#00",
        "(1. 5) vcan0 123#00", "(1.0000000000) vcan0 123#00"}) {
    CandumpRecord r{};
    std::string error;
    EXPECT_FALSE(parse(line, r, error)) << line;
    EXPECT_FALSE(error.empty()) << line;
  }
}

// An error frame printed with R would not come back as the same frame (candump prints an error
// frame's data): refused.
TEST(CandumpParseHostile, RemoteErrorFrameIsRefused) {
  CandumpRecord r{};
  std::string error;
  EXPECT_FALSE(parse("(1.000000) vcan0 20000004#R", r, error));
  EXPECT_EQ(error, "an error frame cannot be a remote frame");
}

// Round trip over both recorded logs: each line re-formats to itself, byte for byte.
TEST(CandumpParseHostile, SampleLogsRoundTripLineByLine) {
  for (const char* name : {"sample.log", "vcan0-capture.log"}) {
    std::ifstream in(std::string(AUV_DOCS_LOGS_DIR) + "/" + name);
    ASSERT_TRUE(in) << name;
    std::string line;
    std::size_t n = 0;
    while (std::getline(in, line)) {
      CandumpRecord r{};
      std::string error;
      ASSERT_TRUE(parse(line, r, error)) << name << ": " << line << ": " << error;
      EXPECT_EQ(format_candump_line(r.wall_time_ns, r.interface, r.frame), line) << name;
      expect_round_trip(line);
      ++n;
    }
    EXPECT_GT(n, 1000U) << name;
  }
}

// Round trip over edge cases: extended, remote with and without a length, error frames with
// extra flag bits, no data, separators, lower case, other whitespace, short and long fractions,
// odd interface names.
TEST(CandumpParseHostile, EdgeCasesRoundTrip) {
  for (const char* line : {
           "(0.0) vcan0 000#",
           "(0000000000.000000) vcan0 7FF#0011223344556677",
           "(1.1) can0 1FFFFFFF#R",
           "(1.123456789) x 00000123#R8",
           "(1.5) vcan0 123#R0",
           "(2.000001) vcan0 3FFFFFFF#00",
           "(2.000001) vcan0 FFFFFFFF#0102",
           "(3.25) vcan0 123#de.ad.be.ef",
           "  (4.000000)\tvcan0\t123#00  \r",
           "(5.000000) a)b(c 123#00",
           "(6.000000) vcan0 00000000#",
           "(1765500000.000250) vcan0 100#E100000000000000",
       }) {
    expect_round_trip(line);
  }
}

// A directory is not a log: open() says so (fopen() of a directory succeeds on Linux and every
// read then fails, which used to read as an empty log).
TEST(CandumpReaderHostile, DirectoryIsRefusedAtOpen) {
  CandumpReader r;
  std::string error;
  EXPECT_FALSE(r.open("/", error));
  EXPECT_EQ(error, "/: is a directory, not a candump log");
  CandumpReplayBus bus;
  EXPECT_FALSE(bus.open("/", error));
  EXPECT_NE(error.find("is a directory"), std::string::npos) << error;
}

struct FileCloser {
  void operator()(std::FILE* f) const { (void)std::fclose(f); }
};

// A read error is reported, not taken for the end of the log.
TEST(CandumpReaderHostile, ReadErrorIsReported) {
  CandumpReader r;
  std::string error;
  // Reading /proc/self/mem at offset 0 fails with EIO (page 0 is never mapped).
  ASSERT_TRUE(r.open("/proc/self/mem", error)) << error;
  CandumpRecord rec{};
  EXPECT_FALSE(r.next(rec));
  EXPECT_EQ(r.read_error(), "Input/output error");
  CandumpReader dir;
  // Owned here, so that the early return of a failing ASSERT closes it too.
  const std::unique_ptr<std::FILE, FileCloser> f(std::fopen("/", "r"));
  ASSERT_NE(f, nullptr);
  dir.attach(f.get());
  EXPECT_FALSE(dir.next(rec));
  EXPECT_EQ(dir.read_error(), "Is a directory");
  dir.close();
}

// A line longer than kMaxCandumpLineLength (a binary file without newlines) is one malformed
// line, kept at the bound in memory, and the next line is read normally.
TEST(CandumpReaderHostile, EndlessLineIsOneBadLine) {
  const std::string path = ::testing::TempDir() + "candump_long_line.log";
  {
    std::ofstream out(path, std::ios::binary);
    out << std::string(1'000'000, 'A') << "\n(1.000000) vcan0 123#00\n";
  }
  CandumpReader r;
  std::string error;
  ASSERT_TRUE(r.open(path, error)) << error;
  CandumpRecord rec{};
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.frame.id, 0x123U);
  EXPECT_EQ(r.bad_lines(), 1U);
  EXPECT_EQ(r.last_error(), "line 1: longer than 512 characters");
  EXPECT_TRUE(r.read_error().empty());
  std::remove(path.c_str());
}

}  // namespace
