// hal/text_file: the UTF-8 check every TOML reader runs before toml++ (toml++ 3.3.0 reaches
// __builtin_unreachable on some invalid UTF-8), and the whole-file read with clear errors.
#include "auv/hal/text_file.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace {
using auv::hal::first_invalid_utf8;
using auv::hal::read_text_file;
using auv::hal::utf8_error;
constexpr std::size_t kValid = std::string_view::npos;

TEST(Utf8, AcceptsWellFormedText) {
  EXPECT_EQ(first_invalid_utf8(""), kValid);
  EXPECT_EQ(first_invalid_utf8("plain ASCII = 1\n"), kValid);
  EXPECT_EQ(first_invalid_utf8("\xC2\xB5s \xE2\x9C\x93 \xF0\x9F\x9A\x80"), kValid);  // µs ✓ 🚀
  EXPECT_EQ(first_invalid_utf8("\xED\x9F\xBF"), kValid);      // U+D7FF, below the surrogates
  EXPECT_EQ(first_invalid_utf8("\xEE\x80\x80"), kValid);      // U+E000, above them
  EXPECT_EQ(first_invalid_utf8("\xF4\x8F\xBF\xBF"), kValid);  // U+10FFFF
  EXPECT_EQ(first_invalid_utf8(std::string_view("a\0b", 3)), kValid);  // NUL is UTF-8
}

// Every kind of malformed sequence, at its offset.
TEST(Utf8, RefusesEachMalformedSequenceAtItsOffset) {
  EXPECT_EQ(first_invalid_utf8("ab\x80"), 2U);            // lone continuation byte
  EXPECT_EQ(first_invalid_utf8("a\xC0\xAF"), 1U);         // overlong '/'
  EXPECT_EQ(first_invalid_utf8("\xC1\xBF"), 0U);          // overlong
  EXPECT_EQ(first_invalid_utf8("\xE0\x80\xAF"), 0U);      // overlong 3-byte
  EXPECT_EQ(first_invalid_utf8("\xF0\x80\x80\xAF"), 0U);  // overlong 4-byte
  EXPECT_EQ(first_invalid_utf8("xy\xED\xA0\x80"), 2U);    // surrogate U+D800
  EXPECT_EQ(first_invalid_utf8("\xF4\x90\x80\x80"), 0U);  // above U+10FFFF
  EXPECT_EQ(first_invalid_utf8("\xF5\x80\x80\x80"), 0U);  // F5..FF never appear
  EXPECT_EQ(first_invalid_utf8("\xFF"), 0U);
  EXPECT_EQ(first_invalid_utf8("ok\xE2\x9C"), 2U);        // truncated at the end
  EXPECT_EQ(first_invalid_utf8("\xE2\x28\xA1"), 0U);      // bad continuation
  EXPECT_EQ(first_invalid_utf8("\xF0\x9F\x9A\x28"), 0U);  // bad last continuation
  EXPECT_EQ(utf8_error("key = \"\xC3\x28\""), "invalid UTF-8 at byte offset 7");
  EXPECT_EQ(utf8_error("fine"), "");
}

class TextFile : public ::testing::Test {
 protected:
  std::string path_ = ::testing::TempDir() + "auv_text_file_test.toml";
  void write(const std::string& bytes) {
    std::ofstream out(path_, std::ios::binary);
    out << bytes;
  }
  void TearDown() override { std::remove(path_.c_str()); }
};

TEST_F(TextFile, ReadsAWholeFile) {
  const std::string text = "[loop]\nperiod_ms = 50.0  # \xC2\xB5\n" + std::string(20000, '#');
  write(text);
  std::string out;
  std::string error;
  ASSERT_TRUE(read_text_file(path_, out, error)) << error;
  EXPECT_EQ(out, text);
}

TEST_F(TextFile, EachFailureSaysWhatIsWrongWithThePath) {
  std::string out;
  std::string error;
  EXPECT_FALSE(read_text_file("/nonexistent/dir/cfg.toml", out, error));
  EXPECT_EQ(error, "/nonexistent/dir/cfg.toml: no such file");
  EXPECT_FALSE(read_text_file("/", out, error));
  EXPECT_EQ(error, "/: is a directory, not a file");
  EXPECT_FALSE(read_text_file("/proc/self/mem", out, error));  // read(2) fails with EIO
  EXPECT_EQ(error, "/proc/self/mem: cannot read: Input/output error");
  write("[loop]\n\xFF\xFE binary");
  EXPECT_FALSE(read_text_file(path_, out, error));
  EXPECT_EQ(error, path_ + ": invalid UTF-8 at byte offset 7");
  write(std::string(100, 'x'));
  EXPECT_FALSE(read_text_file(path_, out, error, 64));
  EXPECT_EQ(error, path_ + ": larger than 64 bytes");
}

}  // namespace
