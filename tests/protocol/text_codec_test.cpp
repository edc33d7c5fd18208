// The text helpers the tools and writers share (auv/protocol/text_codec.hpp): a JSON string and
// one hex digit.
#include "auv/protocol/text_codec.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using auv::proto::hex_digit_value;
using auv::proto::json_escape;
using auv::proto::json_string;

// Quote and backslash escaped, \n and \t by name, every other control character as \u00XX, the
// rest (UTF-8 included) copied; json_string() puts the body between quotes.
TEST(TextCodec, JsonStringEscapesWhatJsonRequires) {
  EXPECT_EQ(json_escape("plain"), "plain");
  EXPECT_EQ(json_escape("a\"b\\c"), "a\\\"b\\\\c");
  EXPECT_EQ(json_escape("l1\nl2\tx"), "l1\\nl2\\tx");
  EXPECT_EQ(json_escape(std::string("\x01\x1f", 2)), "\\u0001\\u001f");
  EXPECT_EQ(json_escape(std::string("nul\0", 4)), "nul\\u0000");
  EXPECT_EQ(json_escape("\xC2\xB5s"), "\xC2\xB5s");  // µs passes through
  EXPECT_EQ(json_string(""), "\"\"");
  EXPECT_EQ(json_string("say \"hi\"\n"), "\"say \\\"hi\\\"\\n\"");
}

TEST(TextCodec, HexDigitValueTakesEitherCaseAndRefusesTheRest) {
  EXPECT_EQ(hex_digit_value('0'), 0);
  EXPECT_EQ(hex_digit_value('9'), 9);
  EXPECT_EQ(hex_digit_value('a'), 10);
  EXPECT_EQ(hex_digit_value('F'), 15);
  for (const char c : {'g', 'G', ' ', '/', ':', '@', '`', 'x'}) {
    EXPECT_EQ(hex_digit_value(c), -1) << c;
  }
}

}  // namespace
